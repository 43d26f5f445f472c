"""CSV files: columns, time columns, comments, locale, and what is refused."""

from __future__ import annotations

import numpy as np
import pytest
from bcm_encoders import (
    encode_csv,
)
from readers_support import CSV, assert_exact

from service.readers import (
    ReaderError,
    TooManySamples,
    decode_samples,
)


def test_csv_single_column_round_trips_exactly(samples: np.ndarray) -> None:
    record = decode_samples(encode_csv(samples), content_type=CSV)
    assert_exact(record, samples.astype(np.float64))  # text is read as float64
    assert (record.fs_hz, record.source_format) == (None, "csv")


def test_csv_time_column_gives_the_rate(samples: np.ndarray) -> None:
    record = decode_samples(encode_csv(samples, header="time,accel", fs_hz=12000), filename="a.csv")
    assert_exact(record, samples.astype(np.float64))
    assert record.fs_hz == pytest.approx(12000, rel=1e-9)
    assert (record.channel, record.metadata["time_column"]) == ("accel", "time")


def test_csv_time_column_without_header(samples: np.ndarray) -> None:
    record = decode_samples(encode_csv(samples[:100], fs_hz=2560), content_type=CSV)
    assert_exact(record, samples[:100].astype(np.float64))
    assert record.fs_hz == pytest.approx(2560, rel=1e-9)


def test_csv_time_in_milliseconds_and_named_columns() -> None:
    text = "Time [ms];Drive end;Fan end\n0,0;0,5;1\n0,5;-0,25;2\n1,0;1,5e-1;3\n"
    record = decode_samples(text.encode(), content_type=CSV, channel="drive END")
    assert_exact(record, np.array([0.5, -0.25, 0.15]))
    assert record.fs_hz == pytest.approx(2000.0)
    assert_exact(decode_samples(text.encode(), content_type=CSV, channel=2), np.array([1, 2, 3.0]))


def test_csv_comments_give_fs_and_rpm_and_tabs_and_quotes_work() -> None:
    text = '# fs_hz = 48000\n# rpm: 1772\n"x"\t"y"\n1\t"2"\n3\t4\n'
    record = decode_samples(text.encode(), content_type="text/tab-separated-values", channel="y")
    assert_exact(record, np.array([2.0, 4.0]))
    assert (record.fs_hz, record.rpm) == (48000.0, 1772.0)


def test_csv_is_locale_free(samples: np.ndarray) -> None:
    import locale

    before = locale.setlocale(locale.LC_NUMERIC)
    try:
        for name in ("de_DE.UTF-8", "fr_FR.UTF-8"):
            try:
                locale.setlocale(locale.LC_NUMERIC, name)
            except locale.Error:
                continue
            assert_exact(
                decode_samples(encode_csv(samples[:50]), content_type=CSV),
                samples[:50].astype(np.float64),
            )
    finally:
        locale.setlocale(locale.LC_NUMERIC, before)


def test_csv_signal_column_is_the_default_among_several() -> None:
    record = decode_samples(b"a,signal,b\n1,2,3\n4,5,6\n", content_type=CSV)
    assert_exact(record, np.array([2.0, 5.0]))


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", r"csv: no data lines \(the file is empty\)"),
        ("# only a comment\n\n", r"csv: no data lines"),
        ("x,y\n", r"csv: a header \(x, y\) but no data lines"),
        ("x,y\n1,2\n3\n", r"csv: line 3 has 1 fields, expected 2"),
        ("x\n1\n2\nabc\n", r"csv: line 4, column 1: 'abc', not a number"),
        ("x,y\n1,\n", r"csv: line 2, column 2: an empty field"),
        ("1,2,3\n4,5,6\n", r"csv: 3 data columns \(0, 1, 2\): choose one with channel"),
        ("a,b\n1,2\n", r"csv: 2 data columns \(a, b\)"),
        ("a,b\n1,2\n", r"csv: 2 data columns"),
        ("x\n1\nnan\n", r"csv: column 'x': sample 1 is NaN"),
        ("1\n-inf\n", r"csv: column 0: sample 1 is -inf"),
        ("t,x\n0,1\n1,2\n5,3\n", r"csv: time column 't' is not evenly increasing"),
        ("t,x\n0,1\n0,2\n", r"csv: time column 't' is not evenly increasing"),
        ("t,x\n0,1\n", r"csv: time column 't' needs at least 2 rows"),
        ("# fs_hz = fast\n1\n", r"csv: line 1: fs_hz in a comment must be a number, got 'fast'"),
        ("# fs_hz = -5\n1\n", r"csv: fs_hz in a comment must be > 0 and finite, got -5.0"),
    ],
)
def test_rejects_malformed_csv(text: str, message: str) -> None:
    with pytest.raises(ReaderError, match=message):
        decode_samples(text.encode(), content_type=CSV)


def test_rejects_csv_with_unknown_column_or_binary_data() -> None:
    with pytest.raises(ReaderError, match=r"csv: no column named 'z' \(columns: x, y\)"):
        decode_samples(b"x,y\n1,2\n", content_type=CSV, channel="z")
    with pytest.raises(ReaderError, match=r"csv: no column 5: the file has 2"):
        decode_samples(b"x,y\n1,2\n", content_type=CSV, channel=5)
    with pytest.raises(ReaderError, match=r"csv: binary data \(NUL bytes\)"):
        decode_samples("1\n2\n".encode("utf-16"), content_type=CSV)


def test_csv_windows_line_endings_and_trailing_comments() -> None:
    text = "# fs_hz = 100\r\nx\r\n1.5 # first\r\n\r\n-2\r\n# done\r\n"
    record = decode_samples(text.encode(), content_type=CSV)
    assert_exact(record, np.array([1.5, -2.0]))
    assert record.fs_hz == 100.0


def test_csv_over_max_samples_before_parsing(samples: np.ndarray) -> None:
    with pytest.raises(TooManySamples, match=r"csv: file holds 4096 samples"):
        decode_samples(encode_csv(samples), content_type=CSV, max_samples=4095)

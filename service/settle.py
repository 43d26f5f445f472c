"""The inputs of a diagnosis, settled once from the caller's values and the file's.

A sampling rate given beside one read from the file must agree with it to rounding
(``RTOL``): a record at another rate than its header says cannot be diagnosed, and which
of the two is wrong is the user's to say. A shaft speed given beside the file's wins,
since files often carry a nominal speed; the difference is reported in ``notes``. The
load is the caller's, else the measurement point's default, else unknown.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from model.bearing import BearingGeometry
from model.diagnosis import Diagnosis, diagnose

# A value given and the file's may differ by rounding only (a header stores fs in float32).
RTOL = 1e-6


class SettleError(ValueError):
    """The inputs cannot be settled: a value is missing, or given and file disagree."""


@dataclass(frozen=True)
class Names:
    """How the caller gives fs and speed, for the messages (a query field, a flag, ...)."""

    fs_hz: str
    rpm: str


@dataclass(frozen=True)
class Settled:
    """What a record is diagnosed with."""

    fs_hz: float
    rpm: float
    geometry: BearingGeometry
    load_n: float | None
    # given values that override the file's, one sentence each
    notes: tuple[str, ...] = ()

    @property
    def shaft_speed_hz(self) -> float:
        return self.rpm / 60.0


def _disagree(given: float, from_file: float) -> bool:
    return abs(given - from_file) > RTOL * abs(from_file)


def settle(
    *,
    fs_hz: float | None,
    rpm: float | None,
    file_fs_hz: float | None,
    file_rpm: float | None,
    geometry: BearingGeometry,
    load_n: float | None = None,
    default_load_n: float | None = None,
    source: str,
    names: Names,
) -> Settled:
    """Settle fs, speed, geometry and load of one record; ``SettleError`` says what is wrong.

    ``source`` names where the file's values come from ("npz file"), ``names`` how the
    caller gives its own (``fs_hz``, ``--fs-hz``, ...).
    """
    if fs_hz is not None and file_fs_hz is not None and _disagree(fs_hz, file_fs_hz):
        raise SettleError(
            f"{names.fs_hz}={fs_hz:g} contradicts the sampling rate in the {source} "
            f"({file_fs_hz:g} Hz)"
        )
    fs = fs_hz if fs_hz is not None else file_fs_hz
    if fs is None:
        raise SettleError(
            f"fs_hz is required: the {source} does not give the sampling rate (give {names.fs_hz})"
        )
    notes: list[str] = []
    if rpm is not None and file_rpm is not None and _disagree(rpm, file_rpm):
        notes.append(f"{names.rpm}={rpm:g} overrides the speed in the {source} ({file_rpm:g} rpm)")
    speed = rpm if rpm is not None else file_rpm
    if speed is None:
        raise SettleError(
            f"rpm is required: the {source} does not give the shaft speed (give {names.rpm})"
        )
    load = load_n if load_n is not None else default_load_n
    return Settled(
        fs_hz=float(fs), rpm=float(speed), geometry=geometry, load_n=load, notes=tuple(notes)
    )


def diagnose_settled(
    samples: Any, settled: Settled, *, model_matching: bool, signature_store: Any = None
) -> Diagnosis:
    """``model.diagnosis.diagnose`` on ``samples`` with the settled inputs."""
    return diagnose(
        samples,
        fs_hz=settled.fs_hz,
        geometry=settled.geometry,
        shaft_speed_hz=settled.rpm / 60.0,
        load_n=settled.load_n,
        model_matching=model_matching,
        signature_store=signature_store,
    )

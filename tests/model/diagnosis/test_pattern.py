"""The envelope pattern of a simulated response: known-answer signals, filter law."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal as ssig

from model.diagnosis.signatures.pattern import HIGHPASS_ORDER, _analytic_gain, patterns

FS_HZ = 54_000.0


@pytest.mark.parametrize(("n_fft", "cut_hz"), [(10_800, 3_000.0), (4_096, 600.0), (999, 12_000.0)])
def test_gain_is_the_butterworth_forward_and_backward_and_one_sided(
    n_fft: int, cut_hz: float
) -> None:
    gain = _analytic_gain(n_fft, cut_hz, FS_HZ)
    f = np.arange(n_fft // 2 + 1) * FS_HZ / n_fft
    sos = ssig.butter(HIGHPASS_ORDER, cut_hz, btype="highpass", fs=FS_HZ, output="sos")
    _, h = ssig.sosfreqz(sos, worN=f, fs=FS_HZ)
    want = np.abs(h) ** 2
    want[1 : (n_fft + 1) // 2] *= 2.0
    np.testing.assert_allclose(gain, want, rtol=1e-9, atol=1e-15)
    assert gain[0] == 0.0
    assert not gain.flags.writeable


def test_envelope_lines_of_a_modulated_tone_burst_train() -> None:
    # A 5 kHz carrier, amplitude (1 + m cos 2 pi f_mod t) at each impact, impacts at f0:
    # its squared envelope has lines at k f0 and k f0 +/- f_mod; a modulation depth of
    # 0 leaves no sidebands.
    f0, f_mod, n = 107.0, 29.95, 10_800
    t = np.arange(n) / FS_HZ
    burst = np.exp(-((t * f0) % 1.0) * 12.0)  # decays within a period
    carrier = np.sin(2 * np.pi * 5_000.0 * t)
    steady = burst * carrier
    modulated = (1.0 + 0.6 * np.cos(2 * np.pi * f_mod * t)) * burst * carrier
    (h_s, s_s), (h_m, s_m) = patterns(
        np.stack([steady, modulated]),
        fs_hz=FS_HZ,
        fault_hz=f0,
        modulation_hz=f_mod,
        highpass_hz=1_000.0,
    )
    assert max(h_s) == 1.0 and max(h_m) == 1.0
    # steady: sidebands at the leakage floor of a 6-turn Hann window
    assert max(s_s) < 0.02
    # modulated: the sideband / carrier ratio of a squared AM envelope (1 + m cos)^2,
    # m / (1 + m^2 / 2) = 0.51 at m = 0.6
    assert s_m[0] == pytest.approx(0.6 / (1 + 0.18), rel=0.1)
    # the harmonics of a burst that decays within its period fall off slowly, alike
    np.testing.assert_allclose(h_s, h_m, rtol=0.1)
    assert all(math.isfinite(v) for v in (*h_s, *s_s, *h_m, *s_m))


def test_filter_removes_what_lies_below_the_cut_off() -> None:
    # a strong 200 Hz sway under the impacts: high-passed away, the pattern stays
    f0, n = 107.0, 10_800
    t = np.arange(n) / FS_HZ
    impacts = np.exp(-((t * f0) % 1.0) * 12.0) * np.sin(2 * np.pi * 5_000.0 * t)
    sway = 50.0 * np.sin(2 * np.pi * 200.0 * t)
    (h_clean, _), (h_sway, _) = patterns(
        np.stack([impacts, impacts + sway]),
        fs_hz=FS_HZ,
        fault_hz=f0,
        modulation_hz=29.95,
        highpass_hz=2_000.0,
    )
    np.testing.assert_allclose(h_sway, h_clean, rtol=1e-3)

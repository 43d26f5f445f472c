"""Calibrated confidence: the probability that a verdict is right.

The detection statistics (``significance``, -log10 of a false-alarm
probability) rank evidence but are not probabilities of being right: a
spectrum full of machine lines, a nominal speed that is far off or a short
record make a strong statistic less trustworthy. ``calibrated_confidence``
maps the statistics of a verdict to the probability that it is right with a
logistic model (Platt 1999) per kind of verdict, fitted on a simulated
bank (``make_bank``) that spans what real machines show: bearings with fault
orders near whole shaft orders, speeds, SNRs down to -15 dB, slip 0-3 %,
wrong nominal speeds, shaft harmonics and their sidebands, line-frequency and
gear lines, resonances, knocks, healthy machines full of discrete lines.

The coefficients below are the output of ``bearing-cm calibrate`` (seed and
size as in ``BANK_SEED``, ``BANK_SIZE``) for this version of the diagnosis: the
bank, the features and the prior were fixed before any real record was scored,
the coefficients are fitted again on that bank when the diagnosis changes, and
no real record takes part in them.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from model.bearing import BearingGeometry, fault_frequencies
from model.errors import ParameterError

BANK_SEED = 20261218
BANK_SIZE = 4000
FAULT_LABELS = ("outer", "inner", "ball")
# The penalty of a Gaussian prior of scale 2.5 on each coefficient (Gelman et al. 2008,
# a weakly informative prior): it keeps a verdict kind that the bank separates almost
# perfectly from getting coefficients, and confidences, without bound.
PRIOR_RIDGE = 1.0 / 2.5**2
# Knots of the winner's log10(1 + significance) in the fault model: round decades.
_KNOTS = (2.0, 3.0)

# Logistic coefficients (intercept first) over ``features``; fitted by
# ``fit_calibration`` on ``make_bank(BANK_SEED, BANK_SIZE)``.
FAULT_COEFFICIENTS = (-1.0639, -0.18, -0.8397, 2.2084, 1.054, 4.761)
HEALTHY_COEFFICIENTS = (0.9113, -0.2869, 0.1324, -0.1655)


def features(
    verdict: str,
    significance: dict[str, float],
    *,
    speed_refined: bool,
    n_revolutions: float,
    decoy_p: float = 1.0,
) -> np.ndarray:
    """The calibration model's inputs for one verdict (intercept term included).

    Fault verdicts: speed confirmed (0/1), ``log10(revolutions)``, ``-log10`` of
    the decoy p-value, and the winner's ``l = log10(1 + s_win)`` as two hinges,
    ``max(l - 2, 0)`` and ``max(l - 3, 0)``. On the bank the share of right calls
    does not grow with ``s_win`` up to about 100, then rises to nearly all above
    1000: one linear term in ``l`` cannot follow that (it left the strongest calls
    under-confident and those near 300 over-confident), and the lead over the
    runner-up family added nothing once the hinges were there. With positive
    hinge coefficients the confidence never falls as the evidence grows. Healthy: the
    strongest family's ``s`` (how close it came to the threshold), speed
    confirmed, ``log10(revolutions)``. ``significance`` holds the families that
    count.
    """
    revs = math.log10(max(n_revolutions, 1.0))
    refined = 1.0 if speed_refined else 0.0
    if verdict in FAULT_LABELS:
        level = math.log10(1 + min(significance.get(verdict, 0.0), 1e4))
        return np.array(
            [
                1.0,
                refined,
                revs,
                -math.log10(min(max(decoy_p, 1e-6), 1.0)),
                max(level - _KNOTS[0], 0.0),
                max(level - _KNOTS[1], 0.0),
            ]
        )
    strongest = max([*significance.values(), 0.0])
    return np.array([1.0, min(strongest, 10.0), refined, revs])


def calibrated_confidence(
    verdict: str,
    significance: dict[str, float],
    *,
    speed_refined: bool,
    n_revolutions: float,
    decoy_p: float = 1.0,
    coefficients: tuple[Sequence[float], Sequence[float]] | None = None,
) -> float:
    """Probability, 0-1, that ``verdict`` is right; 0 for ``no_call`` (it claims nothing).

    ``coefficients`` (fault, healthy) default to the fitted constants.
    """
    if verdict == "no_call":
        return 0.0
    fault_w, healthy_w = coefficients or (FAULT_COEFFICIENTS, HEALTHY_COEFFICIENTS)
    z = features(
        verdict,
        significance,
        speed_refined=speed_refined,
        n_revolutions=n_revolutions,
        decoy_p=decoy_p,
    )
    w = np.asarray(fault_w if verdict in FAULT_LABELS else healthy_w, dtype=float)
    return float(1.0 / (1.0 + math.exp(-float(np.clip(z @ w, -50, 50)))))


def fit_calibration(x: np.ndarray, right: np.ndarray, *, ridge: float = PRIOR_RIDGE) -> np.ndarray:
    """Logistic-regression coefficients for P(right | x), by penalised maximum likelihood.

    Parameters
    ----------
    x : ndarray, shape (n, p)
        ``features`` of n verdicts (first column the intercept).
    right : ndarray of bool, shape (n,)
        Whether each verdict was right.
    ridge : float
        L2 penalty on the non-intercept coefficients: ``1 / scale**2`` of a Gaussian
        prior (default ``PRIOR_RIDGE``).

    References
    ----------
    Gelman, A., Jakulin, A., Pittau, M. G., Su, Y.-S. (2008). A weakly informative
    default prior distribution for logistic and other regression models. Annals of
    Applied Statistics 2(4), 1360-1383.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(right, dtype=float)
    if x.ndim != 2 or y.shape != (x.shape[0],) or x.shape[0] == 0:
        raise ParameterError(f"x must be (n, p) and right (n,), got {x.shape} and {y.shape}")
    penalty = np.full(x.shape[1], ridge)
    penalty[0] = 0.0

    def loss(w: np.ndarray) -> tuple[float, np.ndarray]:
        z = x @ w
        # log(1 + e^z) - y z, stable for both signs
        ll = np.logaddexp(0.0, z) - y * z
        p = 1.0 / (1.0 + np.exp(-z))
        return float(ll.sum() + 0.5 * (penalty * w * w).sum()), x.T @ (p - y) + penalty * w

    import scipy.optimize as sopt  # here: only the calibration fit needs the optimiser

    res = sopt.minimize(loss, np.zeros(x.shape[1]), jac=True, method="L-BFGS-B")
    return np.asarray(res.x)


@dataclass(frozen=True)
class BankRecord:
    """One simulated record of the calibration bank and what it truly is."""

    samples: np.ndarray
    fs_hz: float
    geometry: BearingGeometry
    rpm: float  # the nominal speed handed to the diagnosis (may be off)
    true_rpm: float
    label: str  # healthy, outer, inner or ball
    snr_db: float
    case: str  # what the machine holds besides the bearing


_FS_CHOICES_HZ = (12000.0, 25600.0, 48000.0, 51200.0)
_CASES = ("clean", "shaft_lines", "mains_and_gear", "machine_lines", "knocks")
# Fault power against the noise floor. The lower part of the range is below what any
# envelope spectrum shows (an incipient fault, or one the machine masks): "healthy" must
# be as confident as "no visible fault" is reliable, not more.
_SNR_DB = (-35.0, 10.0)


def _geometry(rng: np.random.Generator, near_integer: bool) -> BearingGeometry:
    """A random deep-groove geometry; ``near_integer`` makes a fault order sit near one."""
    for _ in range(1000):
        z = int(rng.integers(7, 17))
        ratio = float(rng.uniform(0.15, 0.32))
        pitch = float(rng.uniform(0.02, 0.12))
        if z * math.asin(ratio) >= 0.95 * math.pi:  # the balls must fit
            continue
        g = BearingGeometry(
            name="bank", n_balls=z, ball_diameter_m=ratio * pitch, pitch_diameter_m=pitch
        )
        if not near_integer:
            return g
        ff = fault_frequencies(g, shaft_speed_hz=1.0)
        orders = (ff.bpfo_hz, ff.bpfi_hz, 2.0 * ff.bsf_hz)
        if min(abs(o - round(o)) for o in orders) < 0.03:
            return g
    raise ParameterError("no bearing geometry drawn")  # pragma: no cover


def _ring(rng: np.random.Generator, fs: float, f_res: float, n: int) -> np.ndarray:
    """Impulse response of one structural resonance (damped sine, 2-8 % damping)."""
    zeta = float(rng.uniform(0.02, 0.08))
    wn = 2 * np.pi * f_res
    t = np.arange(int(fs * 6 / (zeta * f_res)) + 1) / fs
    h = np.exp(-zeta * wn * t) * np.sin(wn * np.sqrt(1 - zeta * zeta) * t)
    return h[: max(n, 1)]


def _fault_train(
    rng: np.random.Generator,
    label: str,
    geometry: BearingGeometry,
    fr: float,
    fs: float,
    n: int,
) -> np.ndarray:
    """Impacts at the fault rate (slip, timing jitter, load-zone modulation) ringing a mode."""
    ff = fault_frequencies(geometry, shaft_speed_hz=fr)
    slip = float(rng.uniform(0.0, 0.03))
    rate = {"outer": ff.bpfo_hz, "inner": ff.bpfi_hz, "ball": ff.bsf_hz}[label]
    if label in ("outer", "ball"):
        rate *= 1.0 - slip  # the cage lags: outer and ball rates fall
    else:
        rate *= 1.0 + slip * ff.ftf_hz / max(ff.bpfi_hz, 1e-9)
    duration = n / fs
    jitter = float(rng.uniform(0.001, 0.02))
    t = np.arange(0.0, duration, 1.0 / rate)
    t = t + rng.normal(0.0, jitter / rate, t.size)
    t = t[(t >= 0) & (t < duration)]
    amp = np.ones(t.size)
    if label == "inner":
        # the defect passes the load zone once a turn
        depth = float(rng.uniform(0.3, 1.0))
        amp = 1.0 + depth * np.cos(2 * np.pi * fr * t + rng.uniform(0, 2 * np.pi))
    elif label == "ball":
        # the ball strikes both races (twice a spin) and enters the load zone once a cage turn
        t = np.sort(np.concatenate([t, t + 0.5 / rate]))
        t = t[t < duration]
        depth = float(rng.uniform(0.3, 1.0))
        amp = 1.0 + depth * np.cos(2 * np.pi * ff.ftf_hz * t + rng.uniform(0, 2 * np.pi))
        # the ball's spin axis wanders, so its defect meets the races only in some cage
        # turns (Smith & Randall 2015: ball faults are the least regular)
        turn = np.floor(t * ff.ftf_hz).astype(int)
        exposed = rng.random(int(turn.max(initial=0)) + 1) < rng.uniform(0.2, 1.0)
        amp = amp * exposed[turn]
    amp = np.clip(amp, 0.0, None) * rng.uniform(0.7, 1.3, t.size)
    x = np.zeros(n)
    idx = np.rint(t * fs).astype(int)
    keep = idx < n
    np.add.at(x, idx[keep], amp[keep])
    f_res = float(rng.uniform(1000.0, min(20000.0, 0.4 * fs)))
    return np.convolve(x, _ring(rng, fs, f_res, n))[:n]


def _machine(
    rng: np.random.Generator, case: str, fr: float, fs: float, n: int, power: float
) -> np.ndarray:
    """What a machine adds besides the bearing, scaled to ``power`` (mean square)."""
    t = np.arange(n) / fs
    out = np.zeros(n)
    if case in ("shaft_lines", "mains_and_gear", "machine_lines"):
        for m in range(1, int(rng.integers(2, 12))):
            out += rng.uniform(0.2, 1.0) / m * np.sin(2 * np.pi * m * fr * t + rng.uniform(0, 6.3))
    if case == "mains_and_gear":
        mains = float(rng.choice([50.0, 60.0]))
        for m in (1, 2, 3):
            out += rng.uniform(0.1, 0.5) * np.sin(2 * np.pi * m * mains * t)
        order = float(rng.uniform(4.0, 40.0))
        for s in (-1, 0, 1):
            out += (0.5 if s else 1.0) * np.sin(2 * np.pi * (order + s) * fr * t)
    if case == "machine_lines":
        # discrete lines at non-integer orders that also modulate a resonance's noise:
        # they show in the envelope spectrum as lines of their own
        f_res = float(rng.uniform(1000.0, min(20000.0, 0.4 * fs)))
        carrier = np.convolve(rng.standard_normal(n), _ring(rng, fs, f_res, n))[:n]
        mod = np.ones(n)
        for _ in range(int(rng.integers(1, 4))):
            order = float(rng.uniform(1.5, 8.0))
            depth = float(rng.uniform(0.2, 0.8))
            for k in (1, 2, 3):
                mod += depth / k * np.cos(2 * np.pi * k * order * fr * t + rng.uniform(0, 6.3))
        out += carrier * mod / max(float(np.std(carrier)), 1e-12) * 0.5
    if case == "knocks":
        for _ in range(int(rng.integers(1, 4))):
            i = int(rng.integers(0, n))
            f_res = float(rng.uniform(500.0, min(8000.0, 0.4 * fs)))
            h = _ring(rng, fs, f_res, n - i)
            out[i : i + h.size] += h * rng.uniform(20, 100)
    ms = float(np.mean(out**2))
    return out * np.sqrt(power / ms) if ms > 0 else out


def make_bank(seed: int, n_records: int) -> Iterator[BankRecord]:
    """The calibration bank: ``n_records`` simulated records, the same for the same seed.

    Each record draws a bearing (a third with a fault order within 3 % of a whole
    shaft order), a sampling rate, a length of 1-6 s, a speed of 300-3600 rpm,
    a label (40 % healthy), an SNR in ``_SNR_DB``, a machine case
    (``_CASES``) and a nominal speed: within 1 % of the truth (70 %), 1-10 % off
    (20 %) or 30-60 % off (10 %).
    """
    for index in range(int(n_records)):
        yield bank_record(seed, index)


def bank_record(seed: int, index: int) -> BankRecord:
    """Record ``index`` of the bank of ``seed`` (each drawn from its own stream)."""
    rng = np.random.default_rng([seed, index])
    geometry = _geometry(rng, near_integer=bool(rng.random() < 1 / 3))
    fs = float(rng.choice(_FS_CHOICES_HZ))
    duration = float(rng.uniform(1.0, 6.0))
    true_rpm = float(rng.uniform(300.0, 3600.0))
    fr = true_rpm / 60.0
    n = int(fs * duration)
    label = str(rng.choice(["healthy", "healthy", "outer", "inner", "ball"]))
    case = str(rng.choice(_CASES))
    snr_db = float(rng.uniform(_SNR_DB[0], _SNR_DB[1]))
    noise = rng.standard_normal(n)
    # coloured floor: white noise through a broad resonance plus white
    f_res = float(rng.uniform(1000.0, 0.4 * fs))
    noise = noise + 0.5 * np.convolve(noise, _ring(rng, fs, f_res, n))[:n] / 10.0
    noise_power = float(np.mean(noise**2))
    x = noise
    if label != "healthy":
        y = _fault_train(rng, label, geometry, fr, fs, n)
        x = x + y * np.sqrt(noise_power * 10 ** (snr_db / 10) / max(np.mean(y**2), 1e-300))
    x = x + _machine(rng, case, fr, fs, n, noise_power * float(rng.uniform(0.1, 3.0)))
    u = rng.random()
    if u < 0.7:
        off = rng.uniform(-0.01, 0.01)
    elif u < 0.9:
        off = rng.choice([-1, 1]) * rng.uniform(0.01, 0.10)
    else:
        off = rng.choice([-1, 1]) * rng.uniform(0.30, 0.60)
    return BankRecord(
        samples=x.astype(np.float32),
        fs_hz=fs,
        geometry=geometry,
        rpm=true_rpm * (1.0 + float(off)),
        true_rpm=true_rpm,
        label=label,
        snr_db=snr_db,
        case=case,
    )

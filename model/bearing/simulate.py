"""The simulator driver: defects, cases, results; ``simulate_response``/``simulate_batch``.

Validate, derive the parameters, integrate the Patil et al. (2010) 2-DOF model with a
fixed-step RK4 kernel, and return the results.

* Time step: at most ``max_step_deg`` (0.1 deg of shaft rotation, as in the paper),
  shortened so that a whole number of steps fits in one output interval ``1 / fs_hz``.
* Start: at rest in the static equilibrium of the initial ball set (defect included);
  the first ``transient_s`` (default ``10 M / c``, at most 1 s) is integrated and
  dropped. ``initial_state="paper"`` starts at the paper's x0 = y0 = 1 um.
* Defect: ``Defect.position_rad`` is the angle of its centre at t = 0 (0 under the
  load, +x); an inner-race defect turns with the shaft.
* Finite ball size (``finite_ball``, default True): over a defect of length L a ball
  of radius r drops at most ``r - sqrt(r^2 - (L/2)^2)``, so the dip it follows is the
  half-sine of depth ``min(H_D, r - sqrt(r^2 - L^2/4))`` (Moazen-Ahmadi et al. 2015).
  ``finite_ball=False`` follows the full depth, as the paper does.
* No randomness: a call is bit-reproducible, and a case gives the same result alone
  or inside a batch.

References
----------
Patil M.S., Mathew J., Rajendrakumar P.K., Desai S., "A theoretical model to predict
the effect of localized defect on vibrations associated with ball bearing", Int. J.
Mech. Sci. 52 (2010) 1193-1201.
Moazen-Ahmadi A., Petersen D., Howard C., "A nonlinear dynamic vibration model of
defective bearings - The importance of modelling the finite size of rolling
elements", MSSP 52-53 (2015) 309-326.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from model import _validate as check
from model._lean import analytic_signal, local_maxima
from model.bearing.contact import load_deflection_factor, static_load_distribution
from model.bearing.dynamics import (
    DEFECT_BALL,
    DEFECT_NONE,
    DEFECT_RACE,
    DynamicsParameters,
    defect_gap,
    integrate_batch,
)
from model.bearing.geometry import BearingGeometry
from model.bearing.kinematics import fault_frequencies
from model.errors import ParameterError
from model.signal.spectrum import Spectrum, amplitude_spectrum

FloatArray = npt.NDArray[np.float64]
DefectLocation = Literal["outer", "inner", "ball"]

# Patil et al. (2010): rotor mass, damping, and initial displacement of their runs.
PATIL_ROTOR_MASS_KG = 3.0
PATIL_DAMPING_N_S_PER_M = 200.0
PATIL_INITIAL_DISPLACEMENT_M = 1e-6
# Their step: the time for 0.1 deg of shaft rotation.
PATIL_STEP_DEG = 0.1


@dataclass(frozen=True)
class Defect:
    """A localized half-sine defect.

    Parameters
    ----------
    race : {"outer", "inner", "ball"}
        Where the defect is ("ball": on ball 0, not in the paper).
    length_m : float
        Length along the rolling direction, m, > 0.
    depth_m : float
        Depth of the half-sine dip, m, > 0.
    position_rad : float, default 0
        Angle of the defect's centre at t = 0, rad; 0 = under the load (+x). For a ball
        defect: its angle on the ball from the outer-race contact point.
    """

    race: DefectLocation
    length_m: float
    depth_m: float
    position_rad: float = 0.0

    def __post_init__(self) -> None:
        check.choice("race", self.race, ("outer", "inner", "ball"))
        object.__setattr__(self, "length_m", check.positive("length_m", self.length_m))
        object.__setattr__(self, "depth_m", check.positive("depth_m", self.depth_m))
        object.__setattr__(self, "position_rad", check.real("position_rad", self.position_rad))


@dataclass(frozen=True)
class SimulationCase:
    """One operating point and defect to simulate.

    Parameters
    ----------
    shaft_speed_hz : float
        Shaft rotation rate f_r, Hz, > 0.
    load_n : float
        Radial load W along +x, N, > 0.
    defect : Defect or None, default None
        None simulates the healthy bearing (varying-compliance vibration only).
    rotor_mass_kg : float, default 3.0
        Rotor mass M, kg, > 0 (Patil et al. 2010).
    damping_n_s_per_m : float, default 200.0
        Viscous damping c, N s/m, >= 0 (Patil et al. 2010).
    radial_clearance_m : float or None, default None
        Overrides the geometry's C_r, m, >= 0.
    load_deflection_factor_n_m15 : float or None, default None
        Overrides K, N/m^1.5, > 0 (default: :func:`model.bearing.load_deflection_factor`).
    cage_angle_rad : float, default 0
        Angle of ball 0 at t = 0, rad.
    """

    shaft_speed_hz: float
    load_n: float
    defect: Defect | None = None
    rotor_mass_kg: float = PATIL_ROTOR_MASS_KG
    damping_n_s_per_m: float = PATIL_DAMPING_N_S_PER_M
    radial_clearance_m: float | None = None
    load_deflection_factor_n_m15: float | None = None
    cage_angle_rad: float = 0.0

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "shaft_speed_hz", check.positive("shaft_speed_hz", self.shaft_speed_hz))
        set_(self, "load_n", check.positive("load_n", self.load_n))
        if self.defect is not None:
            check.instance("defect", self.defect, Defect)
        set_(self, "rotor_mass_kg", check.positive("rotor_mass_kg", self.rotor_mass_kg))
        set_(
            self,
            "damping_n_s_per_m",
            check.non_negative("damping_n_s_per_m", self.damping_n_s_per_m),
        )
        if self.radial_clearance_m is not None:
            set_(
                self,
                "radial_clearance_m",
                check.non_negative("radial_clearance_m", self.radial_clearance_m),
            )
        if self.load_deflection_factor_n_m15 is not None:
            set_(
                self,
                "load_deflection_factor_n_m15",
                check.positive("load_deflection_factor_n_m15", self.load_deflection_factor_n_m15),
            )
        set_(self, "cage_angle_rad", check.real("cage_angle_rad", self.cage_angle_rad))


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Simulated response of one case, time on the last axis.

    Attributes
    ----------
    fs_hz : float
        Output sample rate, Hz.
    acceleration_x, acceleration_y : ndarray, shape (n_samples,)
        Inner-race acceleration along the load (x) and across it (y), m/s^2.
    displacement_x, displacement_y : ndarray, shape (n_samples,)
        Inner-race displacement, m (x includes the static deflection).
    case : SimulationCase
    geometry_name : str
    start_time_s : float
        Time of the first sample (the dropped transient), s.
    time_step_s : float
        RK4 step, s.
    load_deflection_factor_n_m15 : float
        The K used, N/m^1.5.
    defect_depth_m : float
        Depth of the dip the ball centre followed (after the finite-ball correction), m;
        0 without a defect.
    finite_ball : bool
        Whether the finite-ball correction was applied.
    """

    fs_hz: float
    acceleration_x: FloatArray
    acceleration_y: FloatArray
    displacement_x: FloatArray
    displacement_y: FloatArray
    case: SimulationCase
    geometry_name: str
    start_time_s: float
    time_step_s: float
    load_deflection_factor_n_m15: float
    defect_depth_m: float
    finite_ball: bool

    @property
    def n_samples(self) -> int:
        """Number of output samples."""
        return int(self.acceleration_x.shape[-1])

    @property
    def duration_s(self) -> float:
        """Record length n_samples / fs_hz, s."""
        return self.n_samples / self.fs_hz

    @property
    def time_s(self) -> FloatArray:
        """Sample instants, s, shape (n_samples,)."""
        return self.start_time_s + np.arange(self.n_samples) / self.fs_hz


def effective_defect_depth(
    geometry: BearingGeometry, defect: Defect, *, finite_ball: bool
) -> float:
    """Depth of the dip the ball centre follows over a defect, m.

    Parameters
    ----------
    geometry : BearingGeometry
    defect : Defect
    finite_ball : bool
        Apply the finite-ball correction.

    Returns
    -------
    float
        ``defect.depth_m``, or min(depth, r - sqrt(r^2 - (L/2)^2)) with the correction
        (r the ball radius, L the defect length; r when L >= 2 r).

    Raises
    ------
    ParameterError
        If an argument has the wrong type.
    """
    check.instance("geometry", geometry, BearingGeometry)
    check.instance("defect", defect, Defect)
    check.instance("finite_ball", finite_ball, bool)
    if not finite_ball:
        return defect.depth_m
    r = geometry.ball_radius_m
    half = min(0.5 * defect.length_m, r)
    return min(defect.depth_m, r - math.sqrt(r * r - half * half))


def dynamics_parameters(
    geometry: BearingGeometry, case: SimulationCase, *, finite_ball: bool = True
) -> DynamicsParameters:
    """The numbers the equations of motion need for one case.

    Parameters
    ----------
    geometry : BearingGeometry
    case : SimulationCase
    finite_ball : bool, default True
        See the module docstring.

    Returns
    -------
    DynamicsParameters

    Raises
    ------
    ParameterError
        If an argument has the wrong type.
    """
    check.instance("geometry", geometry, BearingGeometry)
    check.instance("case", case, SimulationCase)
    check.instance("finite_ball", finite_ball, bool)
    freqs = fault_frequencies(geometry, shaft_speed_hz=case.shaft_speed_hz)
    omega = 2.0 * math.pi * case.shaft_speed_hz
    omega_c = freqs.cage_speed_rad_s
    k = (
        load_deflection_factor(geometry)
        if case.load_deflection_factor_n_m15 is None
        else case.load_deflection_factor_n_m15
    )
    clearance = (
        geometry.radial_clearance_m if case.radial_clearance_m is None else case.radial_clearance_m
    )
    common: dict[str, Any] = {
        "mass_kg": case.rotor_mass_kg,
        "damping_n_s_per_m": case.damping_n_s_per_m,
        "load_n": case.load_n,
        "load_deflection_factor_n_m15": k,
        "clearance_m": clearance,
        "n_balls": geometry.n_balls,
        "cage_speed_rad_s": omega_c,
        "cage_phase_rad": case.cage_angle_rad,
    }
    defect = case.defect
    if defect is None:
        return DynamicsParameters(**common, defect_mode=DEFECT_NONE)
    if defect.race == "outer":
        mode, rate, radius = DEFECT_RACE, omega_c, geometry.outer_raceway_radius_m
        phase = case.cage_angle_rad - defect.position_rad
    elif defect.race == "inner":
        mode, rate, radius = DEFECT_RACE, omega_c - omega, geometry.inner_raceway_radius_m
        phase = case.cage_angle_rad - defect.position_rad
    else:
        mode, rate, radius = DEFECT_BALL, 2.0 * math.pi * freqs.bsf_hz, geometry.ball_radius_m
        phase = -defect.position_rad
    width = defect.length_m / radius
    if width >= (math.pi if mode == DEFECT_BALL else 2.0 * math.pi / geometry.n_balls):
        raise ParameterError(
            f"length_m {defect.length_m!r} is too long: the defect would span more than "
            "the ball spacing"
        )
    return DynamicsParameters(
        **common,
        defect_mode=mode,
        defect_rate_rad_s=rate,
        defect_phase_rad=phase + 0.5 * width,
        defect_width_rad=width,
        defect_depth_m=effective_defect_depth(geometry, defect, finite_ball=finite_ball),
    )


@functools.lru_cache(maxsize=256)
def _equilibrium_m(
    geometry: BearingGeometry,
    load_n: float,
    cage_angle_rad: float,
    load_deflection_factor_n_m15: float,
    clearance_m: float,
    gap_m: tuple[float, ...],
) -> tuple[float, float]:
    """Inner-race displacement ``(x, y)`` at static equilibrium, m (cached).

    A case whose cage angle is its defect's position (a signature library's cases)
    starts with ball 0 at the defect's centre (``dynamics_parameters``), so the
    equilibrium depends on that ball's drop into it (``effective_defect_depth``, set by
    the defect's length and the ball alone): per load, the healthy cases share one
    solve, and the outer, inner and ball defects of one length another.
    """
    eq = static_load_distribution(
        geometry,
        load_n=load_n,
        cage_angle_rad=cage_angle_rad,
        load_deflection_factor_n_m15=load_deflection_factor_n_m15,
        radial_clearance_m=clearance_m,
        extra_gap_m=np.asarray(gap_m),
    )
    return eq.displacement_x_m, eq.displacement_y_m


def _initial_state(
    geometry: BearingGeometry, params: DynamicsParameters, initial_state: Any
) -> FloatArray:
    if isinstance(initial_state, str):
        check.choice("initial_state", initial_state, ("equilibrium", "paper"))
        if initial_state == "paper":
            return np.array([PATIL_INITIAL_DISPLACEMENT_M, 0.0, PATIL_INITIAL_DISPLACEMENT_M, 0.0])
        x, y = _equilibrium_m(
            geometry,
            params.load_n,
            params.cage_phase_rad,
            params.load_deflection_factor_n_m15,
            params.clearance_m,
            tuple(defect_gap(0.0, params).tolist()),
        )
        return np.array([x, 0.0, y, 0.0])
    state = np.asarray(initial_state, dtype=float)
    if state.shape != (4,) or not np.all(np.isfinite(state)):
        raise ParameterError(
            "initial_state must be 'equilibrium', 'paper' or 4 finite numbers "
            f"(x, x', y, y'), got {initial_state!r}"
        )
    return state


def simulate_batch(
    geometry: BearingGeometry,
    cases: Sequence[SimulationCase],
    *,
    duration_s: float = 1.0,
    fs_hz: float = 20_000.0,
    transient_s: float | None = None,
    finite_ball: bool = True,
    max_step_deg: float = PATIL_STEP_DEG,
    max_step_s: float | None = None,
    initial_state: str | npt.ArrayLike = "equilibrium",
    n_threads: int | None = None,
) -> list[SimulationResult]:
    """Simulate many cases of one bearing in one compiled, parallel call.

    Parameters
    ----------
    geometry : BearingGeometry
    cases : sequence of SimulationCase
        Non-empty; a grid of defect sizes, positions, speeds, loads ...
    duration_s : float, default 1.0
        Length of the returned record, s, > 0 (at least 2 samples).
    fs_hz : float, default 20000
        Output sample rate, Hz, > 0.
    transient_s : float or None
        Start-up time integrated and dropped, s, >= 0; default 10 M / c (five decay
        time constants), at most 1 s, 0 without damping.
    finite_ball : bool, default True
        Finite-ball-size correction of the defect depth (see the module docstring).
    max_step_deg : float, default 0.1
        Largest RK4 step as shaft rotation, deg, > 0.
    max_step_s : float or None
        Largest RK4 step, s, > 0 (for slow shafts, whose 0.1 deg step would be long).
    initial_state : "equilibrium", "paper" or array_like shape (4,)
        Start at rest in static equilibrium, at the paper's x0 = y0 = 1 um, or at the
        given (x, x', y, y') in SI.
    n_threads : int or None
        Threads sharing the cases, >= 1; default one per CPU core. Results do not
        depend on it.

    Returns
    -------
    list of SimulationResult
        One per case, in order.

    Raises
    ------
    ParameterError
        Naming the invalid argument.
    SimulationError
        If the integration diverged.

    Notes
    -----
    The equations are those of :mod:`model.bearing.dynamics` (Patil et al., Int. J.
    Mech. Sci. 52 (2010) 1193-1201), integrated with classical RK4 at a fixed step.
    """
    check.instance("geometry", geometry, BearingGeometry)
    if isinstance(cases, SimulationCase) or not isinstance(cases, Sequence) or not cases:
        raise ParameterError(f"cases must be a non-empty sequence of SimulationCase, got {cases!r}")
    for i, case in enumerate(cases):
        check.instance(f"cases[{i}]", case, SimulationCase)
    duration = check.positive("duration_s", duration_s)
    fs = check.positive("fs_hz", fs_hz)
    n_samples = round(duration * fs)
    if n_samples < 2:
        raise ParameterError(f"duration_s * fs_hz must give >= 2 samples, got {duration_s!r}")
    if transient_s is not None:
        transient_s = check.non_negative("transient_s", transient_s)
    check.instance("finite_ball", finite_ball, bool)
    step_deg = check.positive("max_step_deg", max_step_deg)
    step_s = None if max_step_s is None else check.positive("max_step_s", max_step_s)
    if n_threads is not None:
        check.integer("n_threads", n_threads, minimum=1)

    params = [dynamics_parameters(geometry, case, finite_ball=finite_ball) for case in cases]
    states = np.stack([_initial_state(geometry, p, initial_state) for p in params])
    interval = 1.0 / fs
    dts, subs, skips, starts = [], [], [], []
    for case in cases:
        dt_max = math.radians(step_deg) / (2.0 * math.pi * case.shaft_speed_hz)
        if step_s is not None:
            dt_max = min(dt_max, step_s)
        n_sub = max(1, math.ceil(interval / dt_max - 1e-9))
        settle = transient_s
        if settle is None:
            c = case.damping_n_s_per_m
            settle = 0.0 if c == 0.0 else min(10.0 * case.rotor_mass_kg / c, 1.0)
        skip_samples = round(settle * fs)
        dts.append(interval / n_sub)
        subs.append(n_sub)
        skips.append(skip_samples * n_sub)
        starts.append(skip_samples * interval)
    out = integrate_batch(
        params,
        states,
        time_steps_s=dts,
        steps_per_sample=subs,
        skip_steps=skips,
        n_samples=n_samples,
        n_threads=n_threads,
    )
    results = []
    for i, (case, p) in enumerate(zip(cases, params, strict=True)):
        rows = out[i]
        rows.flags.writeable = False
        results.append(
            SimulationResult(
                fs_hz=fs,
                acceleration_x=rows[2],
                acceleration_y=rows[3],
                displacement_x=rows[0],
                displacement_y=rows[1],
                case=case,
                geometry_name=geometry.name,
                start_time_s=starts[i],
                time_step_s=dts[i],
                load_deflection_factor_n_m15=p.load_deflection_factor_n_m15,
                defect_depth_m=p.defect_depth_m,
                finite_ball=finite_ball,
            )
        )
    return results


def simulate_response(
    geometry: BearingGeometry, case: SimulationCase, **options: Any
) -> SimulationResult:
    """Simulate one case: :func:`simulate_batch` with a single case.

    Parameters
    ----------
    geometry : BearingGeometry
    case : SimulationCase
    **options
        ``duration_s``, ``fs_hz``, ``transient_s``, ``finite_ball``, ``max_step_deg``,
        ``max_step_s``, ``initial_state``, ``n_threads`` as in :func:`simulate_batch`.

    Returns
    -------
    SimulationResult

    Raises
    ------
    ParameterError
        Naming the invalid argument.
    """
    check.instance("case", case, SimulationCase)
    unknown = set(options) - {
        "duration_s",
        "fs_hz",
        "transient_s",
        "finite_ball",
        "max_step_deg",
        "max_step_s",
        "initial_state",
        "n_threads",
    }
    if unknown:
        raise ParameterError(f"unknown options {sorted(unknown)!r}")
    return simulate_batch(geometry, [case], **options)[0]


def line_amplitude(
    frequency_hz: FloatArray, amplitude: FloatArray, target_hz: float, *, half_width_hz: float
) -> float:
    """Largest amplitude within ``target_hz`` +/- ``half_width_hz`` of a spectrum.

    Parameters
    ----------
    frequency_hz, amplitude : ndarray, shape (m,)
        A spectrum and its frequency axis.
    target_hz : float
        Centre, Hz, >= 0.
    half_width_hz : float
        Half width of the search band, Hz, > 0.

    Returns
    -------
    float

    Raises
    ------
    ParameterError
        If the band holds no bin or an argument is out of range.
    """
    centre = check.non_negative("target_hz", target_hz)
    half = check.positive("half_width_hz", half_width_hz)
    mask = np.abs(np.asarray(frequency_hz) - centre) <= half
    if not np.any(mask):
        raise ParameterError(f"target_hz {target_hz!r} +/- {half_width_hz!r} holds no bin")
    return float(np.max(np.asarray(amplitude)[mask]))


def _strongest_lines(spectrum: Spectrum, n_lines: int, max_hz: float) -> list[dict[str, float]]:
    keep = (spectrum.frequency_hz > 0.0) & (spectrum.frequency_hz <= max_hz)
    freqs, amps = spectrum.frequency_hz[keep], spectrum.amplitude[keep]
    peaks = local_maxima(amps)
    order = peaks[np.argsort(amps[peaks])[::-1][:n_lines]]
    return [{"frequency_hz": float(freqs[i]), "amplitude": float(amps[i])} for i in order]


def summarize_simulation(
    result: SimulationResult,
    geometry: BearingGeometry,
    *,
    n_lines: int = 5,
    envelope_max_hz: float = 1000.0,
) -> dict[str, Any]:
    """JSON-ready summary of a simulation (what ``bearing-cm simulate --json`` prints).

    Parameters
    ----------
    result : SimulationResult
    geometry : BearingGeometry
        The bearing that was simulated (for its fault frequencies).
    n_lines : int, default 5
        How many of the strongest lines to list, >= 1.
    envelope_max_hz : float, default 1000
        Highest envelope-spectrum frequency searched, Hz, > 0.

    Returns
    -------
    dict
        ``fs_hz``, ``n_samples``, ``duration_s``, ``fault_frequencies_hz`` (FTF, BPFO,
        BPFI, BSF, 2 BSF, f_r), ``spectral_lines`` and ``envelope_lines`` (each a list of
        ``{"frequency_hz", "amplitude"}``, strongest first, amplitudes in m/s^2, of the
        acceleration along the load), plus the case (speed, load, defect) and the
        model options.

    Raises
    ------
    ParameterError
        Naming the invalid argument.

    Notes
    -----
    The envelope is the modulus of the analytic signal of the mean-free acceleration
    along the load; its Hann-windowed amplitude spectrum is searched up to
    ``envelope_max_hz``.
    """
    check.instance("result", result, SimulationResult)
    check.instance("geometry", geometry, BearingGeometry)
    lines = check.integer("n_lines", n_lines, minimum=1)
    env_max = check.positive("envelope_max_hz", envelope_max_hz)
    acc = result.acceleration_x
    spectrum = amplitude_spectrum(acc, fs_hz=result.fs_hz)
    envelope = amplitude_spectrum(np.abs(analytic_signal(acc - acc.mean())), fs_hz=result.fs_hz)
    freqs = fault_frequencies(geometry, shaft_speed_hz=result.case.shaft_speed_hz)
    case = result.case
    defect = None
    if case.defect is not None:
        defect = {
            "race": case.defect.race,
            "length_m": case.defect.length_m,
            "depth_m": case.defect.depth_m,
            "position_rad": case.defect.position_rad,
            "effective_depth_m": result.defect_depth_m,
        }
    return {
        "bearing": geometry.name,
        "fs_hz": result.fs_hz,
        "n_samples": result.n_samples,
        "duration_s": result.duration_s,
        "shaft_speed_hz": case.shaft_speed_hz,
        "load_n": case.load_n,
        "defect": defect,
        "fault_frequencies_hz": {
            "shaft": freqs.shaft_speed_hz,
            "ftf": freqs.ftf_hz,
            "bpfo": freqs.bpfo_hz,
            "bpfi": freqs.bpfi_hz,
            "bsf": freqs.bsf_hz,
            "two_bsf": freqs.two_bsf_hz,
        },
        "spectral_lines": _strongest_lines(spectrum, lines, 0.5 * result.fs_hz),
        "envelope_lines": _strongest_lines(envelope, lines, env_max),
        "rms_acceleration_m_s2": float(np.sqrt(np.mean((acc - acc.mean()) ** 2))),
        "load_deflection_factor_n_m15": result.load_deflection_factor_n_m15,
        "finite_ball": result.finite_ball,
        "time_step_s": result.time_step_s,
    }

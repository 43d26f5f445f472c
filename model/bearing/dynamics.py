"""The Patil et al. (2010) 2-DOF equations of motion and their compiled RK4 integrator.

The inner race (with the shaft, one rigid mass M) moves in x and y inside a rigid outer
race; a constant radial load W acts along +x. Ball i sits at
theta_i = omega_c t + theta_0 + 2 pi i / Z and presses with K max(delta_i, 0)^(3/2),

    delta_i = x cos(theta_i) + y sin(theta_i) - C_r - g_i(t),
    M x'' + c x' + sum_i K max(delta_i, 0)^(3/2) cos(theta_i) = W,
    M y'' + c y' + sum_i K max(delta_i, 0)^(3/2) sin(theta_i) = 0,

where g_i is the dip of a defect under ball i: the half-sine g = h sin(pi psi / phi) for
0 <= psi < phi, psi being the angle the ball has travelled into a defect of angular
length phi. For a race defect psi_i = (omega_rel t + 2 pi i / Z + theta_0 - theta_d +
phi/2) mod 2 pi, with omega_rel = omega_c for the outer race (defect fixed in space) and
omega_c - omega for the inner race (the defect turns with the shaft); theta_d is the
angle of the defect's centre at t = 0, 0 = under the load. For a ball defect (not in
the paper) only ball 0 carries it; the defect spins with the ball at omega_s = 2 pi BSF
and meets a race twice per spin turn, psi = (omega_s t - theta_d + phi/2) mod pi, so the
impacts come at 2 BSF and are modulated at the cage rate as ball 0 travels through the
load zone.

Two forms of the same right-hand side live here: :func:`equations_of_motion`, a plain
numpy function for reference integrators (``scipy.integrate.solve_ivp``) and tests, and
the numba kernels behind :func:`integrate_batch`, a fixed-step classical RK4 that runs
many parameter sets in one call, in parallel threads over parameter sets. Sets that
share the ball count and the step counts (a signature library's sizes and defects)
advance in lockstep as lanes, so the ball sums of several sets run as one vector
instruction; each set's arithmetic, and so every bit of its result, is the one-set
kernel's.
"""

from __future__ import annotations

import math
import os
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from model import _validate as check
from model.bearing.contact import ball_contact_forces
from model.errors import ParameterError, SimulationError

FloatArray = npt.NDArray[np.float64]

DEFECT_NONE = 0
DEFECT_RACE = 1
DEFECT_BALL = 2


@dataclass(frozen=True)
class DynamicsParameters:
    """Every number the equations of motion of one parameter set need, SI.

    Built by :func:`model.bearing.simulate.dynamics_parameters` from a geometry and a
    :class:`~model.bearing.simulate.SimulationCase`.

    Attributes
    ----------
    mass_kg : float
        Rotor mass M.
    damping_n_s_per_m : float
        Viscous damping c.
    load_n : float
        Radial load W along +x.
    load_deflection_factor_n_m15 : float
        Ball load-deflection factor K, N/m^1.5.
    clearance_m : float
        Radial clearance C_r.
    n_balls : int
        Z.
    cage_speed_rad_s : float
        omega_c.
    cage_phase_rad : float
        theta_0, the angle of ball 0 at t = 0.
    defect_mode : int
        0 none, 1 race defect (every ball meets it), 2 ball defect (ball 0 only).
    defect_rate_rad_s : float
        omega_rel (race) or omega_s (ball), rad/s.
    defect_phase_rad : float
        theta_0 - theta_d + phi/2 (race) or -theta_d + phi/2 (ball).
    defect_width_rad : float
        phi, the defect's angular length.
    defect_depth_m : float
        h, the depth of the dip the ball centre follows.
    """

    mass_kg: float
    damping_n_s_per_m: float
    load_n: float
    load_deflection_factor_n_m15: float
    clearance_m: float
    n_balls: int
    cage_speed_rad_s: float
    cage_phase_rad: float = 0.0
    defect_mode: int = DEFECT_NONE
    defect_rate_rad_s: float = 0.0
    defect_phase_rad: float = 0.0
    defect_width_rad: float = 0.0
    defect_depth_m: float = 0.0

    def __post_init__(self) -> None:
        check.positive("mass_kg", self.mass_kg)
        check.non_negative("damping_n_s_per_m", self.damping_n_s_per_m)
        check.positive("load_n", self.load_n)
        check.positive("load_deflection_factor_n_m15", self.load_deflection_factor_n_m15)
        check.non_negative("clearance_m", self.clearance_m)
        check.integer("n_balls", self.n_balls, minimum=3)
        for name in ("cage_speed_rad_s", "cage_phase_rad", "defect_rate_rad_s", "defect_phase_rad"):
            check.real(name, getattr(self, name))
        if self.defect_mode not in (DEFECT_NONE, DEFECT_RACE, DEFECT_BALL):
            raise ParameterError(f"defect_mode must be 0, 1 or 2, got {self.defect_mode!r}")
        check.non_negative("defect_width_rad", self.defect_width_rad)
        check.non_negative("defect_depth_m", self.defect_depth_m)

    def as_row(self) -> FloatArray:
        """The float fields in the order the compiled kernel reads them."""
        return np.array(
            [
                self.mass_kg,
                self.damping_n_s_per_m,
                self.load_n,
                self.load_deflection_factor_n_m15,
                self.clearance_m,
                self.cage_speed_rad_s,
                self.cage_phase_rad,
                self.defect_rate_rad_s,
                self.defect_phase_rad,
                self.defect_width_rad,
                self.defect_depth_m,
            ]
        )


def ball_angles(time_s: float | FloatArray, params: DynamicsParameters) -> FloatArray:
    """Ball angles theta_i at time(s) t, rad, shape (..., Z).

    Raises
    ------
    ParameterError
        If ``params`` is not a DynamicsParameters.
    """
    check.instance("params", params, DynamicsParameters)
    offsets = 2.0 * np.pi * np.arange(params.n_balls) / params.n_balls
    t = np.asarray(time_s, dtype=float)[..., None]
    return params.cage_speed_rad_s * t + params.cage_phase_rad + offsets


def defect_gap(time_s: float | FloatArray, params: DynamicsParameters) -> FloatArray:
    """The dip g_i(t) under each ball, m, shape (..., Z).

    Parameters
    ----------
    time_s : float or array, shape (...)
        Time in s.
    params : DynamicsParameters

    Returns
    -------
    ndarray, shape (..., Z)

    Raises
    ------
    ParameterError
        If ``params`` is not a DynamicsParameters.
    """
    check.instance("params", params, DynamicsParameters)
    z = params.n_balls
    t = np.asarray(time_s, dtype=float)[..., None]
    shape = (*t.shape[:-1], z)
    if params.defect_mode == DEFECT_NONE or params.defect_width_rad <= 0.0:
        return np.zeros(shape)
    base = params.defect_rate_rad_s * t + params.defect_phase_rad
    if params.defect_mode == DEFECT_RACE:
        psi = np.mod(base + 2.0 * np.pi * np.arange(z) / z, 2.0 * np.pi)
        inside = psi < params.defect_width_rad
    else:
        psi = np.broadcast_to(np.mod(base, np.pi), shape)
        inside = (psi < params.defect_width_rad) & (np.arange(z) == 0)
    dip = params.defect_depth_m * np.sin(np.pi * psi / params.defect_width_rad)
    return np.where(inside, dip, 0.0)


def equations_of_motion(time_s: float, state: FloatArray, params: DynamicsParameters) -> FloatArray:
    """Time derivative of the state (x, x', y, y'), the numpy reference form.

    Parameters
    ----------
    time_s : float
        t in s.
    state : ndarray, shape (4,)
        x (m), x' (m/s), y (m), y' (m/s).
    params : DynamicsParameters

    Returns
    -------
    ndarray, shape (4,)
        (x', x'', y', y'').

    Notes
    -----
    The equations of the module docstring; the signature fits
    ``scipy.integrate.solve_ivp(fun, ..., args=(params,))``.

    Raises
    ------
    ParameterError
        If ``params`` is not a DynamicsParameters or ``state`` does not hold 4 values.
    """
    check.instance("params", params, DynamicsParameters)
    if np.shape(state) != (4,):
        raise ParameterError(f"state must have shape (4,), got {np.shape(state)}")
    x, vx, y, vy = state
    _, fx, fy = ball_contact_forces(
        x,
        y,
        ball_angles(time_s, params),
        load_deflection_factor_n_m15=params.load_deflection_factor_n_m15,
        clearance_m=params.clearance_m,
        extra_gap_m=defect_gap(time_s, params),
    )
    m, c = params.mass_kg, params.damping_n_s_per_m
    return np.array([vx, (params.load_n - c * vx - fx) / m, vy, (-c * vy - fy) / m])


def _frame(t, p, mode):
    # Cage orientation and the defect phase of ball 0 at time t.
    cage = p[5] * t + p[6]
    period = math.pi if mode == 2 else 2.0 * math.pi
    return math.cos(cage), math.sin(cage), (p[7] * t + p[8]) % period


def _advance(frame, cos_half, sin_half, dpsi, period):
    # The frame half a step later, by rotation instead of cos/sin; the kernel recomputes
    # it exactly once per output sample, so rounding cannot accumulate.
    c0, s0, psi0 = frame
    psi = psi0 + dpsi
    if psi >= period:
        psi -= period
    elif psi < 0.0:
        psi += period
    return c0 * cos_half - s0 * sin_half, s0 * cos_half + c0 * sin_half, psi


def _acceleration(x, vx, y, vy, c0, s0, psi0, p, mode, offsets, cos_off, sin_off):
    mass, damping, load, k, clearance = p[0], p[1], p[2], p[3], p[4]
    width, depth = p[9], p[10]
    z = offsets.shape[0]
    # A defect shorter than the ball spacing holds at most one ball: for a race defect
    # the one whose phase is psi0 reduced modulo the spacing, for a ball defect ball 0.
    # Finding it first leaves the ball loop free of branches, so it vectorizes.
    hit = -1
    dip = 0.0
    if mode == 1:
        spacing = 2.0 * math.pi / z
        m = int(psi0 / spacing)
        psi = psi0 - m * spacing
        if psi < width:
            hit = (z - m) % z
            dip = depth * math.sin(math.pi * psi / width)
    elif mode == 2 and psi0 < width:
        hit = 0
        dip = depth * math.sin(math.pi * psi0 / width)
    fx = 0.0
    fy = 0.0
    for j in range(z):
        cj = c0 * cos_off[j] - s0 * sin_off[j]
        sj = s0 * cos_off[j] + c0 * sin_off[j]
        delta = max(x * cj + y * sj - clearance - (dip if j == hit else 0.0), 0.0)
        q = k * delta * math.sqrt(delta)
        fx += q * cj
        fy += q * sj
    return (load - damping * vx - fx) / mass, (-damping * vy - fy) / mass


def _slope(x, vx, y, vy, kx, kvx, ky, kvy, a, frame, ctx):
    # The state slope at (x, vx, y, vy) + a * k, for the inner RK4 stages.
    xs, vxs, ys, vys = x + a * kx, vx + a * kvx, y + a * ky, vy + a * kvy
    c0, s0, psi0 = frame
    p, mode, offsets, cos_off, sin_off = ctx
    axs, ays = _acceleration(xs, vxs, ys, vys, c0, s0, psi0, p, mode, offsets, cos_off, sin_off)
    return vxs, axs, vys, ays


def _integrate_kernel(cases, params, modes, n_balls, state0, dt, n_sub, n_skip, out):
    n_out = out.shape[2]
    for case in cases:
        p = params[case]
        mode = modes[case]
        z = n_balls[case]
        offsets = 2.0 * math.pi * np.arange(z) / z
        cos_off = np.cos(offsets)
        sin_off = np.sin(offsets)
        h = dt[case]
        x, vx, y, vy = state0[case, 0], state0[case, 1], state0[case, 2], state0[case, 3]
        step = 0
        ctx = (p, mode, offsets, cos_off, sin_off)
        start = _frame(0.0, p, mode)
        _, ax, _, ay = _slope(x, vx, y, vy, 0.0, 0.0, 0.0, 0.0, 0.0, start, ctx)
        cos_half, sin_half = math.cos(0.5 * h * p[5]), math.sin(0.5 * h * p[5])
        dpsi = 0.5 * h * p[7]
        period = math.pi if mode == 2 else 2.0 * math.pi
        total = n_skip[case] + (n_out - 1) * n_sub[case]
        sample = 0
        while True:
            if step >= n_skip[case] and (step - n_skip[case]) % n_sub[case] == 0:
                out[case, 0, sample] = x
                out[case, 1, sample] = y
                out[case, 2, sample] = ax
                out[case, 3, sample] = ay
                sample += 1
            if step >= total:
                break
            if step % n_sub[case] == 0:
                start = _frame(step * h, p, mode)
            mid = _advance(start, cos_half, sin_half, dpsi, period)
            end = _advance(mid, cos_half, sin_half, dpsi, period)
            # Classical RK4; the stage-1 slope is the acceleration already known.
            k1x, k1vx, k1y, k1vy = vx, ax, vy, ay
            k2x, k2vx, k2y, k2vy = _slope(x, vx, y, vy, k1x, k1vx, k1y, k1vy, 0.5 * h, mid, ctx)
            k3x, k3vx, k3y, k3vy = _slope(x, vx, y, vy, k2x, k2vx, k2y, k2vy, 0.5 * h, mid, ctx)
            k4x, k4vx, k4y, k4vy = _slope(x, vx, y, vy, k3x, k3vx, k3y, k3vy, h, end, ctx)
            x += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x)
            vx += h / 6.0 * (k1vx + 2.0 * k2vx + 2.0 * k3vx + k4vx)
            y += h / 6.0 * (k1y + 2.0 * k2y + 2.0 * k3y + k4y)
            vy += h / 6.0 * (k1vy + 2.0 * k2vy + 2.0 * k3vy + k4vy)
            step += 1
            _, ax, _, ay = _slope(x, vx, y, vy, 0.0, 0.0, 0.0, 0.0, 0.0, end, ctx)
            start = end


def _lanes_frame(cage, fp, defect, cos_off, sin_off, cj, sj, hit, dip):
    # What a frame fixes: each ball's direction (cj, sj, one per ball: the lanes share
    # the cage, whose cos and sin are ``cage``) and, per lane, the ball in the defect
    # (defect phase fp) with its dip, as _acceleration computes them. Two RK4 stages
    # share the midpoint frame, and a step's end serves the next step's start.
    width, depth, mode = defect
    n_lanes = fp.shape[0]
    z = cos_off.shape[0]
    spacing = 2.0 * math.pi / z
    # Branch-free where it can be (it vectorizes); the sine only where a ball is in a defect.
    for c in range(n_lanes):
        psi0 = fp[c]
        m = int(psi0 / spacing)
        race = mode[c] == 1
        psi = psi0 - m * spacing if race else psi0
        inside = (race or mode[c] == 2) and psi < width[c]
        hit[c] = ((z - m) % z if race else 0) if inside else -1
        dip[c] = psi
    for c in range(n_lanes):
        if hit[c] >= 0:
            dip[c] = depth[c] * math.sin(math.pi * dip[c] / width[c])
        else:
            dip[c] = 0.0
    for j in range(z):
        cj[j] = cage[0] * cos_off[j] - cage[1] * sin_off[j]
        sj[j] = cage[1] * cos_off[j] + cage[0] * sin_off[j]


def _lanes_accel(xs, vxs, ys, vys, contact, cj, sj, hit, dip, work, ax, ay):
    # _acceleration of every lane at once, in a frame from _lanes_frame: the ball sum
    # with the lanes innermost, which the compiler vectorizes; each lane's arithmetic is
    # _acceleration's, in its order.
    mass, damping, load, k, clearance = contact
    fx, fy, deltas = work
    n_lanes = xs.shape[0]
    for c in range(n_lanes):
        fx[c] = 0.0
        fy[c] = 0.0
    for j in range(cj.shape[0]):
        cjj = cj[j]
        sjj = sj[j]
        # A ball out of contact in every lane adds exact zeros: skip its square roots.
        n_contact = 0
        for c in range(n_lanes):
            gap = dip[c] if j == hit[c] else 0.0
            delta = max(xs[c] * cjj + ys[c] * sjj - clearance[c] - gap, 0.0)
            deltas[c] = delta
            n_contact += delta > 0.0
        if n_contact == 0:
            continue
        for c in range(n_lanes):
            delta = deltas[c]
            q = k[c] * delta * math.sqrt(delta)
            fx[c] += q * cjj
            fy[c] += q * sjj
    for c in range(n_lanes):
        ax[c] = (load[c] - damping[c] * vxs[c] - fx[c]) / mass[c]
        ay[c] = (-damping[c] * vys[c] - fy[c]) / mass[c]


def _lanes_start(t_step, h, params, lanes, mode, cage, psi):
    # The exact frame at step t_step: the shared cage's (from the first lane) and each
    # lane's defect phase, as _frame gives them.
    first = lanes[0]
    cage[0], cage[1], psi[0] = _frame(t_step * h[0], params[first], mode[0])
    for c in range(1, lanes.shape[0]):
        psi[c] = _frame(t_step * h[c], params[lanes[c]], mode[c])[2]


def _lanes_advance(cage, psi0, turn, cage_out, psi1):
    # _advance of the shared cage and of every lane's defect phase, written out so
    # that it vectorizes.
    cos_half, sin_half, dpsi, period = turn
    cage_out[0] = cage[0] * cos_half - cage[1] * sin_half
    cage_out[1] = cage[1] * cos_half + cage[0] * sin_half
    for c in range(psi0.shape[0]):
        psi = psi0[c] + dpsi[c]
        if psi >= period[c]:
            psi -= period[c]
        elif psi < 0.0:
            psi += period[c]
        psi1[c] = psi


def _lanes_stage(state, a, slope, stage, velocities):
    # The RK4 stage point state + a * slope of every lane (_slope's first line), and a
    # copy of its velocities (the stage's displacement slopes).
    x, vx, y, vy = state
    kx, kvx, ky, kvy = slope
    xs, vxs, ys, vys = stage
    kx_out, ky_out = velocities
    for c in range(x.shape[0]):
        xs[c] = x[c] + a[c] * kx[c]
        vxs[c] = vx[c] + a[c] * kvx[c]
        ys[c] = y[c] + a[c] * ky[c]
        vys[c] = vy[c] + a[c] * kvy[c]
        kx_out[c] = vxs[c]
        ky_out[c] = vys[c]


def _lanes_kernel(lanes, params, modes, n_balls, state0, dt, n_sub, n_skip, out):
    # _integrate_kernel for sets that share the ball count, the step counts and the cage
    # (step, cage speed and phase): they advance in lockstep, one step of all lanes at a
    # time, so the ball sums of the lanes run as vector instructions, and the balls'
    # directions are computed once for all. Per lane, the same operations in the same
    # order (the shared directions are bit for bit each lane's own).
    n_lanes = lanes.shape[0]
    first = lanes[0]
    z = n_balls[first]
    sub = n_sub[first]
    skip = n_skip[first]
    n_out = out.shape[2]
    offsets = 2.0 * math.pi * np.arange(z) / z
    cos_off = np.cos(offsets)
    sin_off = np.sin(offsets)
    mass = np.empty(n_lanes)
    damping = np.empty(n_lanes)
    load = np.empty(n_lanes)
    k = np.empty(n_lanes)
    clearance = np.empty(n_lanes)
    width = np.empty(n_lanes)
    depth = np.empty(n_lanes)
    mode = np.empty(n_lanes, dtype=np.int64)
    h = np.empty(n_lanes)
    half = np.empty(n_lanes)
    sixth = np.empty(n_lanes)
    dpsi = np.empty(n_lanes)
    period = np.empty(n_lanes)
    x = np.empty(n_lanes)
    vx = np.empty(n_lanes)
    y = np.empty(n_lanes)
    vy = np.empty(n_lanes)
    ax = np.empty(n_lanes)
    ay = np.empty(n_lanes)
    for c in range(n_lanes):
        case = lanes[c]
        p = params[case]
        mass[c], damping[c], load[c], k[c], clearance[c] = p[0], p[1], p[2], p[3], p[4]
        width[c], depth[c] = p[9], p[10]
        mode[c] = modes[case]
        h[c] = dt[case]
        half[c] = 0.5 * h[c]
        sixth[c] = h[c] / 6.0
        dpsi[c] = 0.5 * h[c] * p[7]
        period[c] = math.pi if mode[c] == 2 else 2.0 * math.pi
        x[c], vx[c] = state0[case, 0], state0[case, 1]
        y[c], vy[c] = state0[case, 2], state0[case, 3]
    contact = (mass, damping, load, k, clearance)
    defect = (width, depth, mode)
    work = (np.empty(n_lanes), np.empty(n_lanes), np.empty(n_lanes))
    # per frame (start / middle / end): ball directions, the ball in the defect, its dip
    mid_cj, mid_sj = np.empty(z), np.empty(z)
    end_cj, end_sj = np.empty(z), np.empty(z)
    mid_hit, end_hit = np.empty(n_lanes, dtype=np.int64), np.empty(n_lanes, dtype=np.int64)
    mid_dip, end_dip = np.empty(n_lanes), np.empty(n_lanes)
    # frames at the step's start, middle and end: cos and sin of the shared cage angle,
    # each lane's defect phase
    s_cage, m_cage, e_cage = np.empty(2), np.empty(2), np.empty(2)
    sp, mp, ep = np.empty(n_lanes), np.empty(n_lanes), np.empty(n_lanes)
    xs, vxs, ys, vys = np.empty(n_lanes), np.empty(n_lanes), np.empty(n_lanes), np.empty(n_lanes)
    k2vx, k2vy = np.empty(n_lanes), np.empty(n_lanes)
    k3vx, k3vy = np.empty(n_lanes), np.empty(n_lanes)
    k4vx, k4vy = np.empty(n_lanes), np.empty(n_lanes)
    k2x, k2y, k3x, k3y, k4x, k4y = (
        np.empty(n_lanes),
        np.empty(n_lanes),
        np.empty(n_lanes),
        np.empty(n_lanes),
        np.empty(n_lanes),
        np.empty(n_lanes),
    )
    state, stage = (x, vx, y, vy), (xs, vxs, ys, vys)
    cage_turn = 0.5 * h[0] * params[first, 5]
    turn = (math.cos(cage_turn), math.sin(cage_turn), dpsi, period)
    zero = np.zeros(n_lanes)
    spare = (np.empty(n_lanes), np.empty(n_lanes))  # velocities a stage copies, unused
    _lanes_start(0, h, params, lanes, mode, s_cage, sp)
    _lanes_stage(state, zero, (zero, zero, zero, zero), stage, spare)
    _lanes_frame(s_cage, sp, defect, cos_off, sin_off, end_cj, end_sj, end_hit, end_dip)
    _lanes_accel(xs, vxs, ys, vys, contact, end_cj, end_sj, end_hit, end_dip, work, ax, ay)
    total = skip + (n_out - 1) * sub
    step = 0
    sample = 0
    while True:
        if step >= skip and (step - skip) % sub == 0:
            for c in range(n_lanes):
                case = lanes[c]
                out[case, 0, sample] = x[c]
                out[case, 1, sample] = y[c]
                out[case, 2, sample] = ax[c]
                out[case, 3, sample] = ay[c]
            sample += 1
        if step >= total:
            break
        if step % sub == 0:
            _lanes_start(step, h, params, lanes, mode, s_cage, sp)
        _lanes_advance(s_cage, sp, turn, m_cage, mp)
        _lanes_advance(m_cage, mp, turn, e_cage, ep)
        _lanes_frame(m_cage, mp, defect, cos_off, sin_off, mid_cj, mid_sj, mid_hit, mid_dip)
        _lanes_frame(e_cage, ep, defect, cos_off, sin_off, end_cj, end_sj, end_hit, end_dip)
        # Classical RK4 as in _integrate_kernel; the stage-1 slope is (v, a).
        _lanes_stage(state, half, (vx, ax, vy, ay), stage, (k2x, k2y))
        _lanes_accel(xs, vxs, ys, vys, contact, mid_cj, mid_sj, mid_hit, mid_dip, work, k2vx, k2vy)
        _lanes_stage(state, half, (k2x, k2vx, k2y, k2vy), stage, (k3x, k3y))
        _lanes_accel(xs, vxs, ys, vys, contact, mid_cj, mid_sj, mid_hit, mid_dip, work, k3vx, k3vy)
        _lanes_stage(state, h, (k3x, k3vx, k3y, k3vy), stage, (k4x, k4y))
        _lanes_accel(xs, vxs, ys, vys, contact, end_cj, end_sj, end_hit, end_dip, work, k4vx, k4vy)
        for c in range(n_lanes):
            x[c] += sixth[c] * (vx[c] + 2.0 * k2x[c] + 2.0 * k3x[c] + k4x[c])
            vx[c] += sixth[c] * (ax[c] + 2.0 * k2vx[c] + 2.0 * k3vx[c] + k4vx[c])
            y[c] += sixth[c] * (vy[c] + 2.0 * k2y[c] + 2.0 * k3y[c] + k4y[c])
            vy[c] += sixth[c] * (ay[c] + 2.0 * k2vy[c] + 2.0 * k3vy[c] + k4vy[c])
        step += 1
        _lanes_stage(state, zero, (zero, zero, zero, zero), stage, spare)
        _lanes_accel(xs, vxs, ys, vys, contact, end_cj, end_sj, end_hit, end_dip, work, ax, ay)
        s_cage[0], s_cage[1] = e_cage[0], e_cage[1]
        for c in range(n_lanes):
            sp[c] = ep[c]


# nogil lets threads run parallel sets; numba's own parallel=True would double the
# compile time (~20 s of CPU instead of ~9 s) for the same speed-up. Callees first: the
# kernel must find them compiled when it is.
_JIT_OPTIONS: dict[str, dict[str, Any]] = {
    "_frame": {"cache": True, "inline": "always"},
    "_advance": {"cache": True, "inline": "always"},
    "_acceleration": {"cache": True, "inline": "always"},
    "_slope": {"cache": True, "inline": "always"},
    "_integrate_kernel": {"cache": True, "nogil": True},
    "_lanes_start": {"cache": True, "inline": "always"},
    "_lanes_advance": {"cache": True, "inline": "always"},
    "_lanes_stage": {"cache": True, "inline": "always"},
    "_lanes_frame": {"cache": True, "inline": "always"},
    "_lanes_accel": {"cache": True, "inline": "always"},
    "_lanes_kernel": {"cache": True, "nogil": True},
}
_JIT_LOCK = threading.Lock()


def _compiled_kernel() -> tuple[Callable[..., None], Callable[..., None]]:
    """The numba kernels (one set at a time, lanes in lockstep), compiled on first use.

    numba is imported here, not at module import: it costs ~65 MiB of memory, which a
    process that never simulates (one that reads signature libraries from a store)
    need not pay. Compiled or loaded from numba's cache.
    """
    with _JIT_LOCK:
        module = globals()
        if not hasattr(module["_integrate_kernel"], "py_func"):
            import numba

            for name, options in _JIT_OPTIONS.items():
                module[name] = numba.njit(**options)(module[name])
        return module["_integrate_kernel"], module["_lanes_kernel"]


# Sets that share the ball and step counts advance as lanes from this many on: fewer
# lanes do not pay for the per-step work of the lane loops.
MIN_LANES = 8


def _work_items(
    n_balls: np.ndarray,
    n_sub: np.ndarray,
    n_skip: np.ndarray,
    cages: np.ndarray,
    workers: int,
) -> list[tuple[bool, np.ndarray]]:
    """Shares of the sets for the threads: (as lanes?, set indices) per share.

    Sets of one group, the same ball count, steps per sample, skipped steps and cage (a
    row of ``cages``: step, cage speed and phase, so that the lanes share the balls'
    directions), advance in lockstep, a contiguous block of at least ``MIN_LANES`` of
    them per thread; the sets left over run one at a time, interleaved over the threads
    (which balances sets of different cost: speeds).
    """
    keys = zip(
        n_balls.tolist(), n_sub.tolist(), n_skip.tolist(), map(tuple, cages.tolist()), strict=True
    )
    groups: dict[tuple[int, int, int, tuple[float, ...]], list[int]] = {}
    for i, key in enumerate(keys):
        groups.setdefault(key, []).append(i)
    items: list[tuple[bool, np.ndarray]] = []
    single: list[int] = []
    for members in groups.values():
        if len(members) < MIN_LANES:
            single.extend(members)
            continue
        n_blocks = max(1, min(workers, len(members) // MIN_LANES))
        for block in np.array_split(np.asarray(members, dtype=np.int64), n_blocks):
            items.append((True, block))
    if single:
        ordered = np.asarray(sorted(single), dtype=np.int64)
        for i in range(min(workers, ordered.size)):
            items.append((False, ordered[i::workers]))
    return items


def integrate_batch(
    params: Sequence[DynamicsParameters],
    initial_states: npt.ArrayLike,
    *,
    time_steps_s: npt.ArrayLike,
    steps_per_sample: npt.ArrayLike,
    skip_steps: npt.ArrayLike,
    n_samples: int,
    n_threads: int | None = None,
) -> FloatArray:
    """Integrate many parameter sets with fixed-step RK4 in one compiled call.

    Parameters
    ----------
    params : sequence of DynamicsParameters, length N
    initial_states : array_like, shape (N, 4)
        (x, x', y, y') at t = 0, SI.
    time_steps_s : array_like, shape (N,)
        RK4 step h of each set, s, > 0.
    steps_per_sample : array_like of int, shape (N,)
        Steps between two output samples, >= 1.
    skip_steps : array_like of int, shape (N,)
        Steps before the first output sample (the transient), >= 0.
    n_samples : int
        Output samples per set, >= 1.
    n_threads : int or None
        Threads that share the sets, >= 1; default one per CPU core.

    Returns
    -------
    ndarray, shape (N, 4, n_samples)
        x (m), y (m), x'' (m/s^2), y'' (m/s^2) at the output instants
        t_k = h (skip + k steps_per_sample).

    Raises
    ------
    ParameterError
        If the shapes do not match or a step count is out of range.
    SimulationError
        If the integration produced non-finite values.
    """
    n = len(params)
    if n == 0 or not all(isinstance(p, DynamicsParameters) for p in params):
        raise ParameterError(
            f"params must be a non-empty sequence of DynamicsParameters, got {params!r}"
        )
    state0 = np.ascontiguousarray(initial_states, dtype=float)
    dt = np.ascontiguousarray(time_steps_s, dtype=float)
    n_sub = np.ascontiguousarray(steps_per_sample, dtype=np.int64)
    n_skip = np.ascontiguousarray(skip_steps, dtype=np.int64)
    if state0.shape != (n, 4):
        raise ParameterError(f"initial_states must have shape ({n}, 4), got {state0.shape}")
    for name, values in (("time_steps_s", dt), ("steps_per_sample", n_sub), ("skip_steps", n_skip)):
        if values.shape != (n,):
            raise ParameterError(f"{name} must have shape ({n},), got {values.shape}")
    if not np.all(dt > 0) or not np.all(np.isfinite(dt)):
        raise ParameterError(f"time_steps_s must be finite and > 0, got {dt!r}")
    if np.any(n_sub < 1) or np.any(n_skip < 0):
        raise ParameterError(
            f"steps_per_sample >= 1 and skip_steps >= 0, got {n_sub!r}, {n_skip!r}"
        )
    check.integer("n_samples", n_samples, minimum=1)
    if n_threads is not None:
        check.integer("n_threads", n_threads, minimum=1)
    rows = np.ascontiguousarray(np.stack([p.as_row() for p in params]))
    modes = np.array([p.defect_mode for p in params], dtype=np.int64)
    n_balls = np.array([p.n_balls for p in params], dtype=np.int64)
    out = np.empty((n, 4, int(n_samples)))
    workers = min(n, os.cpu_count() or 1) if n_threads is None else min(n, n_threads)
    args = (rows, modes, n_balls, state0, dt, n_sub, n_skip, out)
    one_set, lanes = _compiled_kernel()
    cages = np.column_stack([dt, rows[:, 5], rows[:, 6]])
    items = _work_items(n_balls, n_sub, n_skip, cages, workers)
    if workers == 1 or len(items) == 1:
        for as_lanes, share in items:
            (lanes if as_lanes else one_set)(share, *args)
    else:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            futures = [
                pool.submit(lanes if as_lanes else one_set, share, *args)
                for as_lanes, share in items
            ]
            for future in futures:
                future.result()
    if not np.all(np.isfinite(out)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(out), axis=(1, 2)))[0])
        raise SimulationError(f"integration diverged for parameter set {bad}: {params[bad]!r}")
    return out

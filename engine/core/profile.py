"""Phase timers of the block kernel: each phase of one step of :func:`engine.core.loop`, repeated.

A per-phase profile of the flight kernel (``tests/benchmarks/bench_kernel_phases.py``): Python
lays out a block's arrays as the kernel does, then times ``n`` repetitions of one phase on
them; the phases' costs, weighted by how often a step runs them, add up to (nearly) the whole
kernel's cost per step. Not used by the simulation itself.
"""

from __future__ import annotations

import numpy as np

from engine._jit import njit
from engine.core import autopilot as AP
from engine.core import layout as L
from engine.core.autopilot import control
from engine.core.dynamics import NTRIG, derivatives
from engine.core.follow import (
    LC_KP,
    LC_LAND_BELOW,
    LC_LAND_SPEED,
    LC_SPEED_SCALE,
    NLANE_BUF,
    NLC,
    follow_lanes,
    leg_table,
)
from engine.core.loop import LANES, NMON, _monitor, _wind_index, _wind_lanes, _wind_step

PH_DERIVATIVES, PH_RK4_SUMS, PH_WIND, PH_GUIDANCE, PH_CONTROL, PH_MONITOR = range(6)
#: Names of the phases, in the order of their codes.
PHASES = ("derivatives", "rk4_sums", "wind", "guidance", "control", "monitor")


@njit
def repeat_phase(phase: int, n: int, s: np.ndarray, vp: np.ndarray, cmd: np.ndarray,
                 ap_in: np.ndarray, ap_mem: np.ndarray, gs: np.ndarray, route: np.ndarray,
                 wind_mean: np.ndarray, turb: np.ndarray, turb_dt: float,
                 dt_s: float) -> float:  # fmt: skip
    """Run ``phase`` ``n`` times on a block of :data:`LANES` lanes; returns a checksum (so that
    the work cannot be optimised away)."""
    W = LANES
    n_ko = (L.NX + L.NA) * W
    k1, tmp = np.zeros(n_ko), np.zeros(L.NX * W)
    trig = np.zeros(NTRIG * W)
    mon = np.zeros(NMON * W)
    legs, lb, lc = leg_table(route), np.zeros(NLANE_BUF * W), np.zeros(NLC * W)
    lc[LC_KP * W : (LC_KP + 1) * W] = 1.0
    lc[LC_LAND_BELOW * W : (LC_LAND_BELOW + 1) * W] = 1.0
    lc[LC_LAND_SPEED * W : (LC_LAND_SPEED + 1) * W] = 0.5
    lc[LC_SPEED_SCALE * W : (LC_SPEED_SCALE + 1) * W] = 1.0
    wm, tb = _wind_lanes(wind_mean, turb, np.arange(W), W)
    AP.filter_reciprocals(ap_in, dt_s, W)
    total = 0.0
    for it in range(n):
        t = (it % 1000) * dt_s
        if phase == PH_DERIVATIVES:
            derivatives(s, vp, cmd, k1, trig, W)
            total += k1[it % n_ko]
        elif phase == PH_RK4_SUMS:  # the three stage states and the final update of one step
            for i in range(L.NX * W):
                tmp[i] = s[i] + 0.5 * dt_s * k1[i]
            for i in range(L.NX * W):
                tmp[i] = s[i] + 0.5 * dt_s * tmp[i]
            for i in range(L.NX * W):
                tmp[i] = s[i] + dt_s * tmp[i]
            for i in range(L.NX * W):
                k1[i] += dt_s / 6.0 * (k1[i] + 2.0 * tmp[i] + 2.0 * tmp[i] + k1[i])
            total += k1[it % n_ko]
        elif phase == PH_WIND:
            i_turb, f_turb = _wind_index(t, turb_dt, turb.shape[1])
            _wind_step(i_turb, f_turb, wm, tb, cmd, W)
            total += cmd[4 * W]
        elif phase == PH_GUIDANCE:
            follow_lanes(route, legs, gs, s, ap_in, lc, lb, 3.0, 2.0, dt_s, W)
            total += ap_in[AP.P_TARGET * W]
        elif phase == PH_CONTROL:
            control(s, vp, ap_in, ap_mem, dt_s, W)
            for i in range(4 * W):
                cmd[i] = ap_mem[AP.M_OMEGA * W + i]
            total += cmd[0]
        else:
            _monitor(s, k1, vp, mon, t, dt_s, W)
            total += mon[it % (NMON * W)]
    return total


#: Modes of :func:`rk4_chain`: each step from the last (as the kernel), steps apart but the
#: stages chained, every evaluation from the same state.
CHAIN_STEPS, CHAIN_STAGES, CHAIN_NONE = 0, 1, 2


@njit
def rk4_chain(s0: np.ndarray, vp: np.ndarray, cmd: np.ndarray, n: int, dt_s: float,
              mode: int) -> float:  # fmt: skip
    """``n`` RK4 steps of one lane (W = 1) with the commands held: four :func:`derivatives`
    and the stage sums per step, no autopilot, guidance or checks; returns a checksum.

    ``mode`` :data:`CHAIN_STEPS`: each step starts from the last one's state, as in the
    kernel. :data:`CHAIN_STAGES`: every step starts from ``s0`` (the steps are independent,
    the four stages of a step still depend on each other). :data:`CHAIN_NONE`: all four
    evaluations read ``s0``: no evaluation waits for another. Equal times mean that
    consecutive evaluations do not overlap whether they depend on each other or not: the time
    is one evaluation's own (docs/performance.md 2g).
    """
    W = 1
    s = s0.copy()
    tmp = np.empty_like(s)
    n_ko = L.NX + L.NA
    k1, k2, k3, k4 = np.empty(n_ko), np.empty(n_ko), np.empty(n_ko), np.empty(n_ko)
    trig = np.empty(NTRIG)
    half, sixth = 0.5 * dt_s, dt_s / 6.0
    for _ in range(n):
        derivatives(s, vp, cmd, k1, trig, W)
        for i in range(L.NX):
            tmp[i] = s[i] + half * k1[i]
        derivatives(tmp if mode != CHAIN_NONE else s, vp, cmd, k2, trig, W)
        for i in range(L.NX):
            tmp[i] = s[i] + half * k2[i]
        derivatives(tmp if mode != CHAIN_NONE else s, vp, cmd, k3, trig, W)
        for i in range(L.NX):
            tmp[i] = s[i] + dt_s * k3[i]
        derivatives(tmp if mode != CHAIN_NONE else s, vp, cmd, k4, trig, W)
        if mode == CHAIN_STEPS:
            for i in range(L.NX):
                s[i] += sixth * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        else:
            for i in range(L.NX):
                tmp[i] = s[i] + sixth * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    total: float = s[0] + tmp[0]
    return total

"""The flight kernel: fixed-step RK4 over the whole model, controllers at their own rate.

Python validates, seeds and allocates (``engine.api``); this kernel only computes. Nothing is
allocated inside the step: the states, the four RK4 stage buffers and the controller memory are
arrays made once before the time loop.

The kernel flies ``W`` runs side by side in lock step ("lanes"): the states are flat arrays with
one row of ``W`` lanes per quantity, so the derivative function, where the time goes, vectorises
across the runs (:func:`engine.core.dynamics.derivatives`), as do the autopilot
(:func:`engine.core.autopilot.control`) and the per-step checks (:func:`_monitor`). ``W`` is a
compile-time literal: 1 for a single flight (:func:`fly`), :data:`LANES` for batches
(:func:`fly_block`) and :data:`QUAD_LANES` for the runs a batch's blocks leave over
(:func:`fly_quad`). Guidance switches legs lane by lane, then computes the carrots across the
lanes (:func:`engine.core.follow.follow_lanes`); a timed route is followed lane by lane. A
lane does exactly what a single flight of the same run does, so a batch run replayed alone gives
the same numbers.
"""

from __future__ import annotations

import math
from collections.abc import Callable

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
from engine.core.guidance import G_DONE, G_HOLD, G_LEG, G_YAW, NGS, guide_timed
from engine.core.inputs import FlightConfig, Outputs, RunArrays

#: Lanes of a batch block: 16 doubles per row is the least for which LLVM vectorises the
#: derivative loop (shorter constant trip counts are compiled for size, without the runtime
#: alias checks the loop needs).
LANES = 16
#: Lanes of the narrow block (:func:`fly_quad`): one AVX2 vector of doubles, for the runs that
#: do not fill a 16-lane block (``engine.batch.work_plan``). It vectorises only with
#: ``engine._jit.VECTORIZER_MIN_TRIP_COUNT`` (docs/performance.md §5d).
QUAD_LANES = 4
#: Roll or pitch beyond this (rad) counts as loss of control.
ATTITUDE_LIMIT_RAD = math.radians(80.0)
#: Depth below the ground plane (m) that counts as a crash.
GROUND_CRASH_M = 0.5


@njit
def _record(out: np.ndarray, row: int, t: float, s: np.ndarray, ko: np.ndarray, vp: np.ndarray,
            cmd: np.ndarray, c: int, W: int, leg: float) -> None:  # fmt: skip
    """Write lane ``c`` (state ``s``, derivatives and aux ``ko``) as output row ``row``."""
    o = out[row]
    o[L.O_T] = t
    o[L.O_X], o[L.O_Y], o[L.O_Z] = s[L.S_X * W + c], s[L.S_Y * W + c], s[L.S_Z * W + c]
    o[L.O_VN], o[L.O_VE], o[L.O_VD] = ko[L.S_X * W + c], ko[L.S_Y * W + c], ko[L.S_Z * W + c]
    o[L.O_U], o[L.O_V], o[L.O_W] = s[L.S_U * W + c], s[L.S_V * W + c], s[L.S_W * W + c]
    o[L.O_PHI], o[L.O_THETA] = s[L.S_PHI * W + c], s[L.S_THETA * W + c]
    o[L.O_PSI] = (s[L.S_PSI * W + c] + math.pi) % (2.0 * math.pi) - math.pi
    o[L.O_P], o[L.O_Q], o[L.O_R] = s[L.S_P * W + c], s[L.S_Q * W + c], s[L.S_R * W + c]
    a = L.NX * W + c
    for i in range(4):
        o[L.O_OM1 + i] = s[(L.S_OMEGA + i) * W + c]
        o[L.O_I1 + i] = ko[a + (L.A_I1 + i) * W]
    o[L.O_AIRSPEED] = ko[a + L.A_AIRSPEED * W]
    o[L.O_WN], o[L.O_WE], o[L.O_WD] = cmd[4 * W + c], cmd[5 * W + c], cmd[6 * W + c]
    o[L.O_THRUST] = ko[a + L.A_THRUST * W]
    o[L.O_PPROP] = ko[a + L.A_PPROP * W]
    o[L.O_PAV] = vp[L.V_P_AVIONICS * W + c]
    o[L.O_UBAT] = ko[a + L.A_UBAT * W]
    o[L.O_IBAT] = ko[a + L.A_IBAT * W]
    it_ah = vp[L.V_IT0_AH * W + c] + s[L.S_CHARGE * W + c] / 3600.0
    o[L.O_SOC] = 100.0 * (1.0 - it_ah / vp[L.V_QAH * W + c])
    o[L.O_ENERGY] = s[L.S_ENERGY * W + c]
    o[L.O_LEG] = leg


@njit
def _wind_index(t: float, turb_dt: float, n: int) -> tuple[int, float]:
    """Sample index and interpolation weight of time ``t`` on the turbulence grid of ``n``
    samples: the same for every lane (the runs of a block share the grid), so computed once
    per step rather than once per lane."""
    if n <= 1:
        return 0, 0.0
    x = t / turb_dt
    i = min(int(x), n - 2)
    return i, min(max(x - i, 0.0), 1.0)


#: Turbulence samples per lane-contiguous window of the time loop (:func:`_wind_window`).
WIND_WINDOW = 1024


@njit
def _wind_fill(tb: np.ndarray, turb: np.ndarray, run: np.ndarray, i0: int | np.int64,
               W: int) -> None:  # fmt: skip
    """Rows ``j`` of ``tb`` (m, 3 * W): every lane's turbulence sample ``i0 + j`` (the last
    sample where that is past the end; zeros without turbulence), lane-contiguous.

    ``turb`` is (runs, n, 3): lane ``c`` reading ``turb[run[c], i, k]`` each step is a gather
    from 16 places far apart. Copied into rows of 3 x W values per sample, the step's
    interpolation (:func:`_wind_step`) is one contiguous, vectorised loop.
    """
    n = turb.shape[1]
    for j in range(tb.shape[0]):  # sample by sample: the writes are contiguous
        i = min(i0 + j, n - 1)
        for c in range(W):
            for k in range(3):
                tb[j, k * W + c] = turb[run[c], i, k] if n > 0 else 0.0


@njit
def _wind_lanes(mean: np.ndarray, turb: np.ndarray, run: np.ndarray,
                W: int) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """The lanes' mean wind (3 * W) and all their turbulence (n + 1, 3 * W) (:func:`_wind_fill`;
    row ``n`` repeats the last sample, the upper end of the interpolation when n is 1)."""
    wm = np.empty(3 * W)
    for c in range(W):
        for k in range(3):
            wm[k * W + c] = mean[run[c], k]
    tb = np.zeros((turb.shape[1] + 1, 3 * W))
    _wind_fill(tb, turb, run, np.int64(0), W)  # int64, as the time loop's: one compile
    return wm, tb


@njit
def _wind_window(i: int, i0: np.int64, tb: np.ndarray, turb: np.ndarray, run: np.ndarray,
                 W: int) -> np.int64:  # fmt: skip
    """The first sample of the window ``tb`` holds once step sample ``i`` (and ``i + 1``) are
    in it: ``i0``, or ``i`` after refilling ``tb`` from there (:func:`_wind_fill`).

    The time loop reads the turbulence through a window of :data:`WIND_WINDOW` + 1 rows
    rather than one copy of the whole series: that copy was (n + 1) x 48 doubles per block,
    42 MB for the long survey's time limit, above glibc's 32 MiB mmap threshold a fresh mapping
    per call whose every page faulted (docs/performance.md 5c, 2f). The same numbers."""
    if turb.shape[1] == 0 or (i0 <= i and i + 1 <= i0 + tb.shape[0] - 1):
        return i0
    _wind_fill(tb, turb, run, i, W)
    return np.int64(i)


@njit
def _wind_step(i: int | np.int64, f: float, wm: np.ndarray, tb: np.ndarray, cmd: np.ndarray,
               W: int) -> None:  # fmt: skip
    """Every lane's mean wind plus turbulence interpolated at sample ``i`` + ``f`` (NED, m/s)
    into ``cmd`` rows 4-6 (:func:`_wind_index`, :func:`_wind_lanes`).

    One path, with no row views (``tb[i]``) and no early return, so that once it is inlined
    into the time loop (``engine._jit.INTERNAL_CALLEES``) numba's reference-count pruning
    removes the increments and decrements of its array arguments: two atomic calls per array
    and step otherwise."""
    turbulent = tb.shape[0] > 1
    i1 = i + 1 if turbulent else i
    for j in range(3 * W):
        lo = tb[i, j]
        gust = wm[j] + lo + f * (tb[i1, j] - lo)
        cmd[4 * W + j] = gust if turbulent else wm[j]


@njit
def _step_failure(s: np.ndarray, ko: np.ndarray, vp: np.ndarray, c: int,
                  W: int) -> tuple[int, int]:  # fmt: skip
    """Status and reason if lane ``c``'s state at the step start ends its flight, else (-1, 0)."""
    for i in range(L.NX):
        if not math.isfinite(s[i * W + c]):
            return L.ST_DIVERGED, L.RS_NON_FINITE
    if (abs(s[L.S_PHI * W + c]) > ATTITUDE_LIMIT_RAD
            or abs(s[L.S_THETA * W + c]) > ATTITUDE_LIMIT_RAD):  # fmt: skip
        return L.ST_DIVERGED, L.RS_ATTITUDE
    if s[L.S_Z * W + c] > GROUND_CRASH_M:
        return L.ST_DIVERGED, L.RS_GROUND
    if vp[L.V_BATT_ENDS * W + c] == 0.0:
        return -1, 0
    fail = ko[(L.NX + L.A_BATT_FAIL) * W + c]
    if fail == 1.0:
        return L.ST_DEPLETED, L.RS_SOC
    if fail == 2.0:
        return L.ST_DEPLETED, L.RS_POWER
    if ko[(L.NX + L.A_UBAT) * W + c] <= vp[L.V_CUTOFF_V * W + c]:
        return L.ST_DEPLETED, L.RS_CUTOFF
    return -1, 0


#: Rows of the per-lane monitor array: running minimum voltage, maximum current, time beyond the
#: corrections' fit, maximum airspeed, a flag raised when a lane may have to stop, and the times
#: the voltage first reached the cut-off and the charge was first exhausted (-1: not yet).
MON_VMIN, MON_IMAX, MON_T_CLAMPED, MON_VAIR_MAX, MON_ALERT, MON_T_CUTOFF, MON_T_EMPTY = range(7)
NMON = 7


@njit
def _monitor(s: np.ndarray, ko: np.ndarray, vp: np.ndarray, mon: np.ndarray, t: float,
             dt_s: float, W: int) -> None:  # fmt: skip
    """Update every lane's running extremes; raise ``MON_ALERT`` where :func:`_step_failure`
    could find a reason to stop (a superset of its tests, without branches: vectorised)."""
    for c in range(W):
        a = L.NX * W + c
        u_bat, i_bat = ko[a + L.A_UBAT * W], ko[a + L.A_IBAT * W]
        airspeed = ko[a + L.A_AIRSPEED * W]
        mon[MON_VMIN * W + c] = min(mon[MON_VMIN * W + c], u_bat)
        mon[MON_IMAX * W + c] = max(mon[MON_IMAX * W + c], i_bat)
        beyond = airspeed > vp[L.V_CORR_VMAX * W + c]
        mon[MON_T_CLAMPED * W + c] += dt_s if beyond else 0.0
        mon[MON_VAIR_MAX * W + c] = max(mon[MON_VAIR_MAX * W + c], airspeed)
        at_cutoff = u_bat <= vp[L.V_CUTOFF_V * W + c]
        fail = ko[a + L.A_BATT_FAIL * W]
        t_cut, t_empty = mon[MON_T_CUTOFF * W + c], mon[MON_T_EMPTY * W + c]
        # max(x, -1.0) is x (-1 until set, then a time >= 0), but not to LLVM: a store of "t
        # or the value loaded from there" it turns into a conditional store, which stops the
        # vectoriser or becomes a slow masked store (autopilot.pid_ff).
        mon[MON_T_CUTOFF * W + c] = t if ((t_cut < 0.0) & at_cutoff) else max(t_cut, -1.0)
        mon[MON_T_EMPTY * W + c] = t if ((t_empty < 0.0) & (fail == 1.0)) else max(t_empty, -1.0)
        ends = vp[L.V_BATT_ENDS * W + c] != 0.0
        total = 0.0
        for i in range(L.NX):
            total += s[i * W + c]
        # Bitwise | and & of the tests, not "or" / "and": no branches, so the loop vectorises.
        alert = (
            (total - total != 0.0)  # a NaN or an infinity among the states
            | (abs(s[L.S_PHI * W + c]) > ATTITUDE_LIMIT_RAD)
            | (abs(s[L.S_THETA * W + c]) > ATTITUDE_LIMIT_RAD)
            | (s[L.S_Z * W + c] > GROUND_CRASH_M)
            | (ends & ((fail != 0.0) | at_cutoff))
        )
        mon[MON_ALERT * W + c] = 1.0 if alert else 0.0


@njit
def _finish(y: np.ndarray, status: int, reason: int, t: float, n_out: int,
            steps: int | np.int64, s: np.ndarray, mon: np.ndarray, c: int, W: int,
            leg: float) -> None:  # fmt: skip
    """Write the summary ``y`` of the run lane ``c`` flew (``layout.Y_*``)."""
    y[L.Y_STATUS], y[L.Y_REASON] = status, reason
    y[L.Y_T_END], y[L.Y_N_OUT], y[L.Y_STEPS] = t, n_out, steps
    y[L.Y_ENERGY], y[L.Y_EPROP] = s[L.S_ENERGY * W + c], s[L.S_EPROP * W + c]
    y[L.Y_CHARGE] = s[L.S_CHARGE * W + c]
    y[L.Y_VMIN], y[L.Y_IMAX] = mon[MON_VMIN * W + c], mon[MON_IMAX * W + c]
    y[L.Y_EVENT_T] = t
    y[L.Y_EVENT_X] = s[L.S_X * W + c]
    y[L.Y_EVENT_Y] = s[L.S_Y * W + c]
    y[L.Y_EVENT_Z] = s[L.S_Z * W + c]
    y[L.Y_LEG] = leg
    y[L.Y_T_CLAMPED] = mon[MON_T_CLAMPED * W + c]
    y[L.Y_AIRSPEED_MAX] = mon[MON_VAIR_MAX * W + c]
    y[L.Y_T_CUTOFF], y[L.Y_T_EMPTY] = mon[MON_T_CUTOFF * W + c], mon[MON_T_EMPTY * W + c]


def lanes_kernel(W: int, name: str) -> Callable[[RunArrays, FlightConfig, Outputs, int], None]:
    """The kernel that flies ``W`` runs side by side, compiled as ``name``: Python calls
    :func:`fly`, :func:`fly_quad` and :func:`fly_block`, made here (benchmarks make others).

    ``name(runs, flight, outputs, r0)`` flies runs ``r0 .. r0+W-1`` of the route side by side
    and writes their outputs and summaries. Runs are rows of the per-run arrays
    (:mod:`engine.core.inputs`); lanes past the last run fly copies of run ``r0`` and write
    nothing. ``W`` is a constant of the compiled kernel (numba types a closure's variable as
    a literal, as it does a global), so the loops over the lanes have constant trip counts, and
    each lane count is its own entry point: a wrapper kernel calling one shared kernel with
    a literal ``W`` made LLVM optimise and compile the whole kernel twice, ~1.2 s more of a
    cold compile for the 16 lanes and ~0.7 s for one (docs/performance.md §6).
    """

    def kernel(runs: RunArrays, flight: FlightConfig, outputs: Outputs, r0: int) -> None:
        state0, vp0, gains, wind_mean, turb, yaw0, accel, landing, max_steps = runs
        route, lookahead_m, radius_m, turb_dt, dt_s, ctrl_every, out_every = flight
        out, summary, shared, slot0 = outputs
        n_runs = state0.shape[0]
        run = np.empty(W, dtype=np.int64)  # the run each lane flies
        active = np.zeros(W, dtype=np.bool_)
        for c in range(W):
            active[c] = r0 + c < n_runs
            run[c] = r0 + c if active[c] else r0
        s, tmp = np.empty(L.NX * W), np.empty(L.NX * W)
        vp = np.empty(L.NV * W)
        cmd = np.empty(7 * W)  # rotor speed commands (rows 0-3) and wind (rows 4-6)
        n_ko = (L.NX + L.NA) * W
        k1, k2, k3, k4 = np.empty(n_ko), np.empty(n_ko), np.empty(n_ko), np.empty(n_ko)
        trig = np.empty(NTRIG * W)  # derivatives' scratch
        ap_in = np.zeros(AP.NP * W)  # autopilot inputs and memory (engine.core.autopilot)
        ap_mem = np.zeros(AP.NMEM * W)
        gs = np.zeros((W, NGS))
        mon = np.zeros(NMON * W)
        mon[MON_VMIN * W : (MON_VMIN + 1) * W] = 1e300
        mon[MON_T_CUTOFF * W : (MON_T_EMPTY + 1) * W] = -1.0
        rows = np.zeros(W, dtype=np.int64)
        lc = np.empty(NLC * W)  # per-lane guidance constants (engine.core.follow)
        for c in range(W):
            r = run[c]
            for i in range(L.NX):
                s[i * W + c] = state0[r, i]
            for i in range(L.NV):
                vp[i * W + c] = vp0[r, i]
            for i in range(4):
                cmd[i * W + c] = state0[r, L.S_OMEGA + i]
            for ch in range(L.NCHAN):
                for i in range(L.NG):
                    ap_in[(AP.P_GAINS + ch * L.NG + i) * W + c] = gains[r, ch, i]
            for i in range(4):
                ap_in[(AP.P_ACCEL + i) * W + c] = accel[r, i]
            for i in range(min(landing.shape[1] - 3, 3)):  # track scaler (guide_timed), if given
                ap_in[(AP.P_TRACK + i) * W + c] = landing[r, 3 + i]
            gs[c, G_LEG], gs[c, G_HOLD], gs[c, G_YAW] = 1.0, -1.0, yaw0[r]
            lc[LC_KP * W + c], lc[LC_SPEED_SCALE * W + c] = gains[r, L.C_X, L.G_KP], landing[r, 2]
            lc[LC_LAND_BELOW * W + c], lc[LC_LAND_SPEED * W + c] = landing[r, 0], landing[r, 1]
        dt_c = dt_s * ctrl_every
        AP.filter_reciprocals(ap_in, dt_c, W)
        wm = np.empty(3 * W)
        for c in range(W):
            for k in range(3):
                wm[k * W + c] = wind_mean[run[c], k]
        # The turbulence through a window (_wind_window); one row of zeros without turbulence.
        n_turb = turb.shape[1]
        tb = np.zeros((min(n_turb, WIND_WINDOW) + 1 if n_turb > 0 else 1, 3 * W))
        # The window's first sample; int64 from the start, so that _wind_fill is compiled for
        # int64 alone, not also for ``Literal[int](0)`` (one compile per lane count,
        # test_cold_start).
        i0 = np.int64(0)
        _wind_fill(tb, turb, run, i0, W)
        timed = route[0, L.R_T] == route[0, L.R_T]  # not NaN: a timed route
        legs = leg_table(route)
        lb = np.empty(NLANE_BUF * W)
        half = 0.5 * dt_s
        sixth = dt_s / 6.0
        n_left = 0
        for c in range(W):
            n_left += 1 if active[c] else 0
        # The step count as int64 from the start: from ``n = 0`` numba's type inference first sees
        # ``Literal[int](0)`` at the call of ``_finish`` and compiles it for that too (issue 15).
        n = np.int64(0)
        while n_left > 0:
            t = n * dt_s
            i_turb, f_turb = _wind_index(t, turb_dt, n_turb)
            i0 = _wind_window(i_turb, i0, tb, turb, run, W)
            _wind_step(i_turb - i0, f_turb, wm, tb, cmd, W)
            if n % ctrl_every == 0:
                for c in range(W):
                    if not active[c]:  # padding or finished: parked at its start
                        for i in range(L.NX):
                            s[i * W + c] = state0[run[c], i]
                if timed:  # a timed route's setpoint at t, lane by lane
                    for c in range(W):
                        guide_timed(route, gs[c], t, s[L.S_X * W + c], s[L.S_Y * W + c],
                                    s[L.S_Z * W + c], radius_m, ap_in, c, W)  # fmt: skip
                else:  # the lookahead follower, across the lanes (engine.core.follow)
                    follow_lanes(route, legs, gs, s, ap_in, lc, lb, lookahead_m, radius_m, dt_c, W)
                control(s, vp, ap_in, ap_mem, dt_c, W)
                for i in range(4 * W):
                    cmd[i] = ap_mem[AP.M_OMEGA * W + i]
            derivatives(s, vp, cmd, k1, trig, W)
            _monitor(s, k1, vp, mon, t, dt_s, W)
            due = n % out_every == 0 or n % L.K_EVERY == 0
            for c in range(W):
                if not active[c]:
                    continue
                r = run[c]
                if not (due or mon[MON_ALERT * W + c] != 0.0 or gs[c, G_DONE] != 0.0
                        or n >= max_steps[r]):  # fmt: skip
                    continue
                status, reason = _step_failure(s, k1, vp, c, W)
                if status < 0 and gs[c, G_DONE] != 0.0:
                    status = L.ST_COMPLETED
                if status < 0 and n >= max_steps[r]:
                    status = L.ST_TIME_LIMIT
                if n % L.K_EVERY == 0:
                    shared[slot0 + r] = t
                    if status < 0 and shared[L.K_CANCEL] != 0.0:
                        status = L.ST_CANCELLED
                if n % out_every == 0 or status >= 0:
                    _record(out[r], rows[c], t, s, k1, vp, cmd, c, W, gs[c, G_LEG])
                    rows[c] += 1
                if status >= 0:
                    shared[slot0 + r] = t
                    _finish(summary[r], status, reason, t, rows[c], n, s, mon, c, W, gs[c, G_LEG])
                    active[c] = False
                    n_left -= 1
            if n_left == 0:
                break
            for i in range(L.NX * W):
                tmp[i] = s[i] + half * k1[i]
            derivatives(tmp, vp, cmd, k2, trig, W)
            for i in range(L.NX * W):
                tmp[i] = s[i] + half * k2[i]
            derivatives(tmp, vp, cmd, k3, trig, W)
            for i in range(L.NX * W):
                tmp[i] = s[i] + dt_s * k3[i]
            derivatives(tmp, vp, cmd, k4, trig, W)
            for i in range(L.NX * W):
                s[i] += sixth * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            n += 1

    kernel.__name__ = kernel.__qualname__ = name
    return njit(kernel)


#: Fly run ``r0`` alone (:func:`lanes_kernel` with one lane).
fly = lanes_kernel(1, "fly")
#: Fly runs ``r0 .. r0 + LANES - 1`` side by side (:func:`lanes_kernel`, :data:`LANES` lanes).
fly_block = lanes_kernel(LANES, "fly_block")
#: Fly runs ``r0 .. r0 + QUAD_LANES - 1`` side by side (:func:`lanes_kernel`,
#: :data:`QUAD_LANES` lanes): the runs left over from the 16-lane blocks.
fly_quad = lanes_kernel(QUAD_LANES, "fly_quad")

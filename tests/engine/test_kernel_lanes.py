"""The block kernel's across-lane pieces (issue 15) against the per-lane code they replaced:
the lookahead follower (``engine.core.follow``), the lane-contiguous wind and the turbulence's
rotation to NED, equal bit for bit; and the autopilot's PID channel and the per-step monitor
rewritten without conditional stores (issue 15, fifth round) against main's."""

from __future__ import annotations

import math

import numpy as np
import pytest

from engine.core import autopilot as AP
from engine.core import layout as L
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
from engine.core.guidance import G_HOLD, G_LEG, G_YAW, NGS, advance, carrot
from engine.core.loop import (
    ATTITUDE_LIMIT_RAD,
    GROUND_CRASH_M,
    MON_ALERT,
    MON_IMAX,
    MON_T_CLAMPED,
    MON_T_CUTOFF,
    MON_T_EMPTY,
    MON_VAIR_MAX,
    MON_VMIN,
    NMON,
    _monitor,
    _wind_fill,
    _wind_index,
    _wind_lanes,
    _wind_step,
    _wind_window,
)
from engine.core.wind import body_to_ned

W = 16


def _route() -> np.ndarray:
    """A climb, two horizontal legs, a leg of no length (a repeated point), then a landing."""
    pts = [(0, 0, 0, 0, 0), (0, 0, -30, 3, 1), (120, 10, -30, 8, 0), (120, 90, -35, 6, 0),
           (120, 90, -35, 6, 0), (0, 0, 0, 1.5, 3)]  # fmt: skip
    route = np.full((len(pts), L.NR), np.nan)
    for k, (x, y, z, speed, kind) in enumerate(pts):
        route[k, [L.R_X, L.R_Y, L.R_Z, L.R_SPEED, L.R_KIND, L.R_HOLD]] = x, y, z, speed, kind, 0
    return route


def _reference(route, gs, x, y, z, kp, land_below, land_speed, scale, look0, radius, dt):
    """The per-lane guidance the kernel ran before the follower across lanes (main f59db48's
    ``loop._guide`` for an untimed route): target x, y, z, yaw, speed, cap."""
    advance(route, gs, x, y, z, radius, dt)
    k = int(gs[G_LEG])
    speed = route[k, L.R_SPEED] * scale
    look = max(look0, 1.2 * speed / kp) if kp > 0.0 else look0
    cx, cy, cz = carrot(route, k, x, y, z, look)
    if (cx - x) * (cx - x) + (cy - y) * (cy - y) > 1.0:
        gs[G_YAW] = math.atan2(cy - y, cx - x)
    cap = land_speed if (route[k, L.R_KIND] == 3 and route[k, L.R_Z] - z < land_below) else 1e9
    return cx, cy, cz, gs[G_YAW], speed, cap


def test_follower_across_lanes_equals_the_per_lane_guidance() -> None:
    route, rng = _route(), np.random.default_rng(7)
    legs = leg_table(route)
    s = np.zeros(L.NX * W)
    gs = np.zeros((W, NGS))
    lc = np.empty(NLC * W)
    gs_ref = []
    for c in range(W):
        k = 1 + c % (route.shape[0] - 1)  # every leg, the one of no length included
        gs[c, G_LEG], gs[c, G_HOLD], gs[c, G_YAW] = k, -1.0, 0.3 * c
        # On the leg, beside it, at its end (leg switching), or right below the carrot.
        a, b = route[k - 1, :3], route[k, :3]
        where = a + (b - a) * rng.uniform(-0.2, 1.05) + rng.normal(0.0, 2.0, 3)
        if c == 5:
            where = b.copy()
        s[L.S_X * W + c], s[L.S_Y * W + c], s[L.S_Z * W + c] = where
        lc[LC_KP * W + c] = 0.0 if c == 3 else rng.uniform(0.5, 2.0)
        lc[LC_LAND_BELOW * W + c], lc[LC_LAND_SPEED * W + c] = 40.0, 0.5
        lc[LC_SPEED_SCALE * W + c] = rng.uniform(0.5, 1.5)
        gs_ref.append(gs[c].copy())
    ap_in = np.zeros(AP.NP * W)
    follow_lanes(route, legs, gs, s, ap_in, lc, np.empty(NLANE_BUF * W), 3.0, 2.0, 0.002, W)
    held = 0
    for c in range(W):
        ref = _reference(route, gs_ref[c], s[L.S_X * W + c], s[L.S_Y * W + c],
                         s[L.S_Z * W + c], lc[LC_KP * W + c], 40.0, 0.5,
                         lc[LC_SPEED_SCALE * W + c], 3.0, 2.0, 0.002)  # fmt: skip
        got = tuple(ap_in[(AP.P_TARGET + i) * W + c] for i in range(4))
        got += (ap_in[AP.P_SPEED * W + c], ap_in[AP.P_CAP * W + c])
        assert got == ref, c  # bit for bit
        np.testing.assert_array_equal(gs[c], gs_ref[c])
        held += gs[c, G_YAW] == 0.3 * c
    assert 0 < held < W  # some lanes kept their yaw, some turned: both paths ran


@pytest.mark.parametrize("n", [0, 1, 7])
def test_lane_contiguous_wind_equals_the_per_lane_interpolation(n: int) -> None:
    rng = np.random.default_rng(n)
    runs = 5
    mean, turb = rng.normal(size=(runs, 3)), rng.normal(size=(runs, n, 3))
    run = np.array([2, 0, 4, 4, 1, 3, 2, 2, 0, 1, 3, 4, 0, 0, 0, 0])  # padding: repeated runs
    wm, tb = _wind_lanes(mean, turb, run, W)
    cmd = np.zeros(7 * W)
    for t in (0.0, 0.013, 0.05, 0.1, 0.1399, 10.0):
        i, f = _wind_index(t, 0.02, n)
        _wind_step(i, f, wm, tb, cmd, W)
        for c in range(W):
            r = run[c]
            for k in range(3):
                if n == 0:
                    want = mean[r, k]
                else:  # main's _wind_at
                    lo = turb[r, i, k]
                    hi = turb[r, i + 1, k] if n > 1 else lo
                    want = mean[r, k] + lo + f * (hi - lo)
                assert cmd[(4 + k) * W + c] == want


def test_turbulence_rotation_equals_the_numpy_expressions() -> None:
    body = np.random.default_rng(3).normal(size=(1000, 3))
    cc, sc = math.cos(2.1), math.sin(2.1)
    ned = np.empty_like(body)
    body_to_ned(body, cc, sc, ned)
    np.testing.assert_array_equal(ned[:, 0], cc * body[:, 0] - sc * body[:, 1])
    np.testing.assert_array_equal(ned[:, 1], sc * body[:, 0] + cc * body[:, 1])
    np.testing.assert_array_equal(ned[:, 2], body[:, 2])


def _pid_main(p, m, ch, err, ff, dt, c, w):
    """main 546ad50's ``autopilot.pid_ff``: the filter's memory held where kd = 0, the
    integrator's update a select, the divisor divided by."""
    g = (AP.P_GAINS + ch * L.NG) * w + c
    kp, ki, kd = p[g + L.G_KP * w], p[g + L.G_KI * w], p[g + L.G_KD * w]
    lo, hi, nf = p[g + L.G_LO * w], p[g + L.G_HI * w], p[g + L.G_N * w]
    k = (AP.M_PID + ch * L.NM) * w + c
    der_mem = m[k + L.M_DER * w]
    der_new = (der_mem + nf * (err - m[k + L.M_PREV * w])) / (1.0 + nf * dt)
    der = der_new if kd != 0.0 else 0.0
    m[k + L.M_DER * w] = der_new if kd != 0.0 else der_mem
    m[k + L.M_PREV * w] = err
    integ = m[k + L.M_INT * w]
    raw = kp * err + integ + kd * der + ff
    out = min(max(raw, lo), hi)
    step = ki * err * dt
    m[k + L.M_INT * w] = integ + step if (out == raw or step * (raw - out) < 0.0) else integ
    return out


@pytest.mark.parametrize("kd", [0.0, 0.02])
def test_pid_equals_mains_division_and_selects(kd: float) -> None:
    """``pid_ff`` with the stored reciprocal of the filter's divisor and the integrator's
    update as a product (no conditional stores) gives main's outputs and integrator, bit for
    bit, through saturation both ways; the filter's memory too where kd != 0."""
    rng, dt, ch = np.random.default_rng(11), 0.01, L.C_U
    p = np.zeros(AP.NP)
    g = AP.P_GAINS + ch * L.NG
    p[g + L.G_KP], p[g + L.G_KI], p[g + L.G_KD] = 1.3, 0.7, kd
    p[g + L.G_LO], p[g + L.G_HI], p[g + L.G_N] = -0.5, 0.8, 100.0
    AP.filter_reciprocals(p, dt, 1)
    assert p[AP.P_DINV + ch] == 1.0 / (1.0 + 100.0 * dt)
    m_new, m_ref = np.zeros(AP.NMEM), np.zeros(AP.NMEM)
    saturated = 0
    for i in range(400):
        err = rng.normal(0.0, 0.1) + (2.0 if 100 <= i < 200 else -2.0 if 250 <= i < 300 else 0.0)
        ff = rng.normal(0.0, 0.1)
        got = AP.pid_ff(p, m_new, ch, err, ff, dt, 0, 1)
        want = _pid_main(p, m_ref, ch, err, ff, dt, 0, 1)
        assert got == want, i
        k = AP.M_PID + ch * L.NM
        assert m_new[k + L.M_INT] == m_ref[k + L.M_INT], i
        assert m_new[k + L.M_PREV] == m_ref[k + L.M_PREV]
        if kd != 0.0:
            assert m_new[k + L.M_DER] == m_ref[k + L.M_DER]
        saturated += got in (-0.5, 0.8)
    assert 20 < saturated < 380  # both the clamped and the free branch ran


def _monitor_main(s, ko, vp, mon, t, dt_s, w):
    """main 546ad50's ``loop._monitor`` (short-circuit tests, selects of the loaded value)."""
    for c in range(w):
        a = L.NX * w + c
        u_bat, i_bat = ko[a + L.A_UBAT * w], ko[a + L.A_IBAT * w]
        airspeed = ko[a + L.A_AIRSPEED * w]
        mon[MON_VMIN * w + c] = min(mon[MON_VMIN * w + c], u_bat)
        mon[MON_IMAX * w + c] = max(mon[MON_IMAX * w + c], i_bat)
        beyond = airspeed > vp[L.V_CORR_VMAX * w + c]
        mon[MON_T_CLAMPED * w + c] += dt_s if beyond else 0.0
        mon[MON_VAIR_MAX * w + c] = max(mon[MON_VAIR_MAX * w + c], airspeed)
        at_cutoff = u_bat <= vp[L.V_CUTOFF_V * w + c]
        empty = ko[a + L.A_BATT_FAIL * w] == 1.0
        t_cut, t_empty = mon[MON_T_CUTOFF * w + c], mon[MON_T_EMPTY * w + c]
        mon[MON_T_CUTOFF * w + c] = t if (t_cut < 0.0 and at_cutoff) else t_cut
        mon[MON_T_EMPTY * w + c] = t if (t_empty < 0.0 and empty) else t_empty
        ends = vp[L.V_BATT_ENDS * w + c] != 0.0
        total = sum(float(s[i * w + c]) for i in range(L.NX))  # Python floats: no warnings
        alert = (
            total - total != 0.0
            or abs(s[L.S_PHI * w + c]) > ATTITUDE_LIMIT_RAD
            or abs(s[L.S_THETA * w + c]) > ATTITUDE_LIMIT_RAD
            or s[L.S_Z * w + c] > GROUND_CRASH_M
            or (ends and (ko[a + L.A_BATT_FAIL * w] != 0.0 or at_cutoff))
        )
        mon[MON_ALERT * w + c] = 1.0 if alert else 0.0


def test_monitor_without_branches_equals_mains() -> None:
    """The branch-free ``_monitor`` (vectorised) raises the alert and keeps the extremes and
    the first cut-off / empty times as main's did, lane by lane, over steps."""
    rng = np.random.default_rng(5)
    vp = np.zeros(L.NV * W)
    vp[L.V_CORR_VMAX * W : (L.V_CORR_VMAX + 1) * W] = 12.0
    vp[L.V_CUTOFF_V * W : (L.V_CUTOFF_V + 1) * W] = 19.8
    vp[L.V_BATT_ENDS * W : (L.V_BATT_ENDS + 1) * W] = rng.integers(0, 2, W)
    mon_new, mon_ref = np.zeros(NMON * W), np.zeros(NMON * W)
    for mon in (mon_new, mon_ref):
        mon[MON_VMIN * W : (MON_VMIN + 1) * W] = 1e300
        mon[MON_T_CUTOFF * W : (MON_T_EMPTY + 1) * W] = -1.0
    alerts = 0
    for step in range(60):
        s = rng.normal(0.0, 0.3, L.NX * W)
        ko = np.zeros((L.NX + L.NA) * W)
        a = L.NX * W
        ko[a + L.A_UBAT * W : a + (L.A_UBAT + 1) * W] = rng.uniform(19.0, 25.0, W)
        ko[a + L.A_IBAT * W : a + (L.A_IBAT + 1) * W] = rng.uniform(0.0, 80.0, W)
        ko[a + L.A_AIRSPEED * W : a + (L.A_AIRSPEED + 1) * W] = rng.uniform(0.0, 15.0, W)
        fails = rng.choice([0.0, 0.0, 1.0, 2.0], W)
        ko[a + L.A_BATT_FAIL * W : a + (L.A_BATT_FAIL + 1) * W] = fails
        c = step % W  # one lane per step beyond a limit, in turn
        kind = step % 5
        if kind == 1:
            s[L.S_PHI * W + c] = 1.5
        elif kind == 2:
            s[L.S_THETA * W + c] = -1.5
        elif kind == 3:
            s[L.S_Z * W + c] = 0.7
        elif kind == 4:
            s[(step % L.NX) * W + c] = np.nan if step % 2 else np.inf
        t = 0.01 * step
        _monitor(s, ko, vp, mon_new, t, 0.01, W)
        _monitor_main(s, ko, vp, mon_ref, t, 0.01, W)
        np.testing.assert_array_equal(mon_new, mon_ref)
        alerts += int(mon_new[MON_ALERT * W : (MON_ALERT + 1) * W].sum())
    assert 0 < alerts < 60 * W
    times = mon_new[MON_T_CUTOFF * W : (MON_T_EMPTY + 1) * W]
    assert len(set(times.tolist())) > 3  # first times set at several steps


@pytest.mark.parametrize("n", [0, 1, 7, 50])
def test_the_wind_window_gives_the_whole_copy_s_wind(n: int) -> None:
    """The time loop's turbulence window (loop._wind_window, refilled as the sample index
    passes its end; here 4 rows, so the longer series are refilled many times) gives the wind
    of the whole lane-contiguous copy bit for bit at every step."""
    rng = np.random.default_rng(10 + n)
    runs = 5
    mean, turb = rng.normal(size=(runs, 3)), rng.normal(size=(runs, n, 3))
    run = np.array([2, 0, 4, 4, 1, 3, 2, 2, 0, 1, 3, 4, 0, 0, 0, 0])
    wm, whole = _wind_lanes(mean, turb, run, W)
    rows = min(n, 3) + 1 if n > 0 else 1
    window = np.zeros((rows, 3 * W))
    _wind_fill(window, turb, run, 0, W)
    i0, refills = 0, 0
    want, got = np.zeros(7 * W), np.zeros(7 * W)
    for step in range(0, 1300, 7):  # past the series' end (t up to 1.3 s, 20 ms samples)
        i, f = _wind_index(step * 1e-3, 0.02, n)
        new_i0 = _wind_window(i, i0, window, turb, run, W)
        refills += new_i0 != i0
        i0 = new_i0
        _wind_step(i, f, wm, whole, want, W)
        _wind_step(i - i0, f, wm, window, got, W)
        np.testing.assert_array_equal(got, want)
    assert refills >= (n - 2) // 3  # a window of 3 sample intervals moved along the series

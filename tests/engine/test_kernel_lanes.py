"""The block kernel's across-lane pieces (issue 15) against the per-lane code they replaced:
the lookahead follower (``engine.core.follow``), the lane-contiguous wind and the turbulence's
rotation to NED, equal bit for bit."""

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
from engine.core.loop import _wind_index, _wind_lanes, _wind_step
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

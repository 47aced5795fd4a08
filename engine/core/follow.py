"""The lookahead waypoint follower for all lanes of a block at once (issue 15).

:func:`engine.core.guidance.carrot` computed lane by lane costs a square root, a division and
scattered reads of the route per lane and controller step. Here the route's legs are turned
into a table once per kernel call (:func:`leg_table`: start, vector, end, length and its
reciprocal, the same numbers ``carrot`` computes), and a controller step is three loops over
the lanes:

1. scalar: :func:`engine.core.guidance.advance` (leg switching, per-lane branches) and a copy of
   each lane's leg row into lane rows (a gather; ``LB_*`` rows of ``lb``);
2. branch-free over contiguous lane rows, so that LLVM vectorises it: the carrot, the leg speed,
   the descent cap, written to the autopilot's target rows;
3. scalar: ``math.atan2`` (a library call, which would stop the vectoriser in loop 2) for the
   lanes whose carrot is far enough for a new yaw.

Every operation is the one ``carrot`` and the old per-lane guidance did, in the same order, so
the numbers are unchanged bit for bit.
"""

from __future__ import annotations

import math

import numpy as np

from engine._jit import njit
from engine.core import autopilot as AP
from engine.core import layout as L
from engine.core.guidance import G_LEG, G_YAW, advance

#: Horizontal distance (m) to the carrot under which the commanded yaw is held.
YAW_HOLD_DISTANCE_M = 1.0

# Columns of the leg table (row k: the leg route[k-1] -> route[k]) and rows of the lane buffer.
LB_AX, LB_AY, LB_AZ, LB_DX, LB_DY, LB_DZ, LB_BX, LB_BY, LB_BZ = range(9)
LB_LEN, LB_INV, LB_SPEED, LB_LAND = 9, 10, 11, 12  # length, 1/length (0 if none), kind == 3
NLB = 13
#: Extra lane rows after the gathered leg: 1.0 where the yaw follows the carrot this step.
LB_FAR = NLB
NLANE_BUF = NLB + 1

# Rows of the per-lane constants (``lane_consts``).
LC_KP, LC_LAND_BELOW, LC_LAND_SPEED, LC_SPEED_SCALE = range(4)
NLC = 4


@njit
def leg_table(route: np.ndarray) -> np.ndarray:
    """Per-leg constants of ``route`` (row k for the leg ending at point k; row 0 unused)."""
    m = route.shape[0]
    legs = np.zeros((m, NLB))
    for k in range(1, m):
        ax, ay, az = route[k - 1, L.R_X], route[k - 1, L.R_Y], route[k - 1, L.R_Z]
        bx, by, bz = route[k, L.R_X], route[k, L.R_Y], route[k, L.R_Z]
        dx, dy, dz = bx - ax, by - ay, bz - az
        length = math.sqrt(dx * dx + dy * dy + dz * dz)
        row = legs[k]
        row[LB_AX], row[LB_AY], row[LB_AZ] = ax, ay, az
        row[LB_DX], row[LB_DY], row[LB_DZ] = dx, dy, dz
        row[LB_BX], row[LB_BY], row[LB_BZ] = bx, by, bz
        row[LB_LEN] = length
        row[LB_INV] = 1.0 / length if length >= 1e-9 else 0.0
        row[LB_SPEED] = route[k, L.R_SPEED]
        row[LB_LAND] = 1.0 if route[k, L.R_KIND] == 3 else 0.0
    return legs


@njit
def follow_lanes(route: np.ndarray, legs: np.ndarray, gs: np.ndarray, s: np.ndarray,
                 ap_in: np.ndarray, lc: np.ndarray, lb: np.ndarray, lookahead_m: float,
                 radius_m: float, dt_c: float, W: int) -> None:  # fmt: skip
    """Guidance of every lane on an untimed route: advance, carrot, yaw, speed, descent cap.

    ``gs`` (W, NGS) the guidance states, ``lc`` (NLC * W) the lanes' constants (``LC_*``:
    the x-channel's kp, the landing's low altitude and speed, the speed factor), ``lb``
    (NLANE_BUF * W) scratch rows. Writes the autopilot's ``P_TARGET``, ``P_SPEED``, ``P_CAP``.
    """
    for c in range(W):  # 1. leg switching and the gather, lane by lane
        x, y, z = s[L.S_X * W + c], s[L.S_Y * W + c], s[L.S_Z * W + c]
        advance(route, gs[c], x, y, z, radius_m, dt_c)
        leg = legs[int(gs[c, G_LEG])]
        for j in range(NLB):
            lb[j * W + c] = leg[j]
    for c in range(W):  # 2. branch-free across lanes (vectorised)
        x, y, z = s[L.S_X * W + c], s[L.S_Y * W + c], s[L.S_Z * W + c]
        ax, ay, az = lb[LB_AX * W + c], lb[LB_AY * W + c], lb[LB_AZ * W + c]
        dx, dy, dz = lb[LB_DX * W + c], lb[LB_DY * W + c], lb[LB_DZ * W + c]
        length, inv = lb[LB_LEN * W + c], lb[LB_INV * W + c]
        speed = lb[LB_SPEED * W + c] * lc[LC_SPEED_SCALE * W + c]
        kp = lc[LC_KP * W + c]
        look = max(lookahead_m, 1.2 * speed / kp) if kp > 0.0 else lookahead_m
        along = ((x - ax) * dx + (y - ay) * dy + (z - az) * dz) * inv
        f = min(max(along, 0.0) + look, length) * inv
        point = length < 1e-9  # a leg of no length: the carrot is its end point
        # The end point loaded whatever ``point`` is: a load inside "x if point else y" is a
        # conditional load to LLVM, which the vectoriser makes a masked load (vmaskmovpd).
        bx, by, bz = lb[LB_BX * W + c], lb[LB_BY * W + c], lb[LB_BZ * W + c]
        cx = bx if point else ax + f * dx
        cy = by if point else ay + f * dy
        cz = bz if point else az + f * dz
        ex, ey = cx - x, cy - y
        far = ex * ex + ey * ey > YAW_HOLD_DISTANCE_M * YAW_HOLD_DISTANCE_M  # no hypot call
        lb[LB_FAR * W + c] = 1.0 if far else 0.0
        ap_in[AP.P_TARGET * W + c], ap_in[(AP.P_TARGET + 1) * W + c] = cx, cy
        ap_in[(AP.P_TARGET + 2) * W + c] = cz
        ap_in[AP.P_SPEED * W + c] = speed
        # & rather than "and" (whose second test would be a conditional load), and the landing
        # speed loaded whatever the test gives, for the same reason.
        landing = (lb[LB_LAND * W + c] != 0.0) & (bz - z < lc[LC_LAND_BELOW * W + c])
        land_speed = lc[LC_LAND_SPEED * W + c]
        ap_in[AP.P_CAP * W + c] = land_speed if landing else 1e9
    for c in range(W):  # 3. the yaw: atan2 is a library call, lane by lane where needed
        if lb[LB_FAR * W + c] != 0.0:
            ex = ap_in[AP.P_TARGET * W + c] - s[L.S_X * W + c]
            ey = ap_in[(AP.P_TARGET + 1) * W + c] - s[L.S_Y * W + c]
            gs[c, G_YAW] = math.atan2(ey, ex)
        ap_in[(AP.P_TARGET + 3) * W + c] = gs[c, G_YAW]

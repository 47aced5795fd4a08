"""Spline waypoints (NAV_SPLINE_WAYPOINT) under the ArduCopter 4.x model against the same
waypoints flown as straight S-curve legs: planned time and length of the reference, and the
energy flown by the kernel (dt 10 ms, no wind), for a 50 m square at 8 m/s and the real
QGroundControl plan with one spline waypoint (tests/data/missions).

``.venv/bin/python tests/benchmarks/bench_spline.py`` (figures in docs/navigation.md).
"""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from app.missions import convert_plan, read_plan
from engine import simulate
from engine.api import SimOptions
from engine.mission import MissionSpec
from engine.navigation import plan_arducopter
from engine.presets import M690A
from engine.wind import WindSpec

VEH = M690A.with_changes(autopilot=replace(M690A.autopilot, navigation="arducopter"))
DATA = Path(__file__).parents[1] / "data" / "missions"


def _row(name: str, spec: MissionSpec) -> None:
    t0 = time.perf_counter()
    plan = plan_arducopter(spec, VEH)
    wall = time.perf_counter() - t0
    length = float(np.linalg.norm(np.diff(plan.route[:, :3], axis=0), axis=1).sum())
    energy = simulate(spec, VEH, WindSpec(), SimOptions(dt_s=0.01)).energy_j
    print(f"{name:38s} {plan.duration_s:8.1f} s {length:8.1f} m {energy / 1e3:8.1f} kJ "
          f"(plan {wall * 1e3:.0f} ms)")  # fmt: skip


def main() -> None:
    square = np.array([[0, 0, -20], [50, 0, -20], [50, 50, -20], [0, 50, -20], [0, 0, -20]],
                      dtype=float)  # fmt: skip
    for flags in (None, [False, True, True, True, False], [True] * 5):
        spline = None if flags is None else np.array(flags)
        spec = MissionSpec(square, cruise_speed_m_s=8.0, takeoff=False, return_to_start=False,
                           land=False, spline=spline)  # fmt: skip
        label = "straight" if flags is None else "".join("S" if f else "-" for f in flags)
        _row(f"square {label}", spec)
    conv = convert_plan(read_plan((DATA / "qgc_ArduPilotSITL-ArduCopter.plan").read_text()),
                        terrain_amsl_m=584.0)  # fmt: skip
    _row("qgc_ArduPilotSITL-ArduCopter straight", replace(conv.spec, spline=None))
    _row("qgc_ArduPilotSITL-ArduCopter spline", conv.spec)


if __name__ == "__main__":
    main()

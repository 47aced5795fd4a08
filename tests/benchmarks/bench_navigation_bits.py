"""Bit-for-bit check of the navigation models between two checkouts: hashes of the planned
routes (and, with ``--series``, of flown series) of every model on a set of missions.

Run it once per checkout, with that checkout's engine first on the path, from a folder
without an ``engine`` of its own, and compare the output line by line (as
``tests/benchmarks/ab_bits.py``)::

    git archive main engine | tar -x -C /tmp/navA
    cd /tmp && PYTHONPATH=/tmp/navA /path/to/checkout/.venv/bin/python \\
        /path/to/checkout/tests/benchmarks/bench_navigation_bits.py [--series]
    cd /tmp && PYTHONPATH=/path/to/checkout /path/to/checkout/.venv/bin/python \\
        /path/to/checkout/tests/benchmarks/bench_navigation_bits.py [--series]

Each line: mission, model, the first 16 hex digits of the SHA-256 of the route's bytes, its
row count and planned duration (``--series``: the flown series at dt 10 ms, no wind, and the
long survey at the fast step with the paper's wind, for each model).
"""

from __future__ import annotations

import hashlib
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

import engine
from engine.api import FAST_OPTIONS, SimOptions, simulate
from engine.mission import MissionSpec
from engine.navigation import flight_route
from engine.presets import M690A
from engine.reference import LONG_SURVEY
from engine.vehicle import VehicleParams
from engine.wind import WindSpec

MODELS = ("lookahead", "arducopter", "arducopter_legacy", "px4")


def _vehicle(model: str, **changes: object) -> VehicleParams:
    return M690A.with_changes(autopilot=replace(M690A.autopilot, navigation=model, **changes))


def _missions() -> dict[str, tuple[MissionSpec, dict[str, object]]]:
    line = {"takeoff": False, "return_to_start": False, "land": False}
    square = np.array([[0, 0, -20], [50, 0, -20], [50, 50, -20], [0, 50, -20], [0, 0, -20.0]])
    three = np.array([[0, 0, -10.0], [40, 0, -10], [40, 40, -10]])
    short = np.array([[0, 0, -10.0], [4, 0, -10], [4, 6, -10], [12, 6, -12], [12, 30, -12]])
    return {
        "long survey": (LONG_SURVEY.mission, {}),
        "one leg": (MissionSpec(np.array([[0, 0, -10.0], [150, 0, -10]]), **line), {}),
        "delay, end": (MissionSpec(three, hold_s=np.array([0.0, 6.0, 0.0]), **line), {}),
        "corner, end": (MissionSpec(three, **line), {}),
        "square 8 m/s": (MissionSpec(square, cruise_speed_m_s=8.0, **line), {}),
        "square -SSS-": (MissionSpec(square, cruise_speed_m_s=8.0,
                                     spline=np.array([False, True, True, True, False]),
                                     **line), {}),
        "square SSSSS, land": (MissionSpec(square, cruise_speed_m_s=8.0, land=True,
                                           spline=np.ones(5, dtype=bool)), {}),
        "corner, land": (MissionSpec(three, return_to_start=False), {}),
        "corner, RTL": (MissionSpec(three), {"rtl_alt_m": 15.0, "rtl_loiter_s": 0.0,
                                             "rtl_speed_m_s": 4.0}),
        "short legs": (MissionSpec(short, **line), {}),
        "12 m/s, jerk 2.5": (MissionSpec(square * 4.0, cruise_speed_m_s=12.0),
                             {"wp_jerk_m_s3": 2.5, "max_accel_m_s2": 1.5}),
    }


def _digest(a: np.ndarray) -> str:
    data = np.ascontiguousarray(np.nan_to_num(a, nan=-7.0)).tobytes()
    return hashlib.sha256(data).hexdigest()[:16]


def main() -> None:
    print("engine", Path(engine.__file__).parent)
    for name, (spec, changes) in _missions().items():
        for model in MODELS:
            v = _vehicle(model, **changes)
            route = flight_route(spec, v)
            print(f"{name:20s} {model:18s} route {_digest(route)} rows {route.shape[0]:6d} "
                  f"end {route[-1, 7]:.6f}")  # fmt: skip
    if "--series" not in sys.argv:
        return
    for name, (spec, changes) in _missions().items():
        if name == "long survey":
            continue
        for model in MODELS:
            r = simulate(spec, _vehicle(model, **changes), WindSpec(), SimOptions(dt_s=0.01))
            print(f"{name:20s} {model:18s} series {_digest(r.series)} "
                  f"energy {r.energy_j!r} time {r.flight_time_s!r}")  # fmt: skip
    for model in MODELS:
        r = simulate(LONG_SURVEY.mission, _vehicle(model), LONG_SURVEY.wind, FAST_OPTIONS)
        print(f"long survey fast     {model:18s} series {_digest(r.series)} "
              f"energy {r.energy_j!r} time {r.flight_time_s!r}")  # fmt: skip


if __name__ == "__main__":
    main()

"""Time per mission leg: each navigation model against the AUTO logs (issue #17, item 3).

    .venv/bin/python tests/benchmarks/bench_navigation_legs.py [--kernel]

For each AUTO log in ``tests/data/logs`` (or ``../shared/data/logs``) the replay's mission
(``app.flightlogs.replay.build_replay``: the CMD items, WPNAV_* / MPC_* limits from the
log's parameters) is planned with each navigation model. The logged time of the leg to
item k is the time between the start of item k and the start of item k + 1 (ArduCopter and
PX4 log an item when it starts, so when the previous one is done; the last item, ended by
a mode change, has none). The predicted leg time is the planned reference's time between
the passes of the same items (the take-off leg from the plan's start). ``--kernel`` also
flies the log's own model, the ArduCopter 4.x S-curve (with its track scaler and
acceleration feed-forward) and the lookahead follower through the kernel and reports the
passes of the flown track (``engine.navigation.waypoint_passes``), for missions without
delays.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from app.flightlogs import parse_log
from app.flightlogs.parser import read_raw
from app.flightlogs.replay import ReplayOptions, build_replay
from engine import simulate
from engine.api import SimOptions
from engine.navigation import plan_arducopter, plan_legacy, plan_px4, waypoint_passes
from engine.presets import M690A

LOGS = Path(__file__).resolve().parents[1] / "data" / "logs"
SHARED = next((p / "shared" / "data" / "logs" for p in Path(__file__).resolve().parents
               if (p / "shared" / "data" / "logs").is_dir()), LOGS)  # fmt: skip
RUNS = ("peterbarker_3.BIN", "beastayyg_sample_AC364_mission_nobatt.bin",
        "px4_pyulog_sample_px4_events_sitl.ulg")  # fmt: skip
PLANS = (("legacy", plan_legacy), ("arducopter", plan_arducopter), ("px4", plan_px4))


def _path(name: str) -> Path:
    return LOGS / name if (LOGS / name).exists() else SHARED / name


def logged_leg_times(path: Path) -> dict[int, float]:
    """Item number -> seconds from its start to the start of the next item (last run)."""
    cmd = read_raw(path).tables.get("CMD")
    if cmd is None:
        return {}
    t, num = cmd.time_s, cmd.columns["CNum"]
    out: dict[int, float] = {}
    for k in range(t.size - 1):
        if num[k + 1] == num[k] + 1 and t[k + 1] > t[k]:
            out[int(num[k])] = float(t[k + 1] - t[k])
    return out


def _leg_times(passes: list[float], sources: list[int],
               holds: list[float]) -> dict[int, float]:  # fmt: skip
    """Item -> time from the end of the previous item (its delay included) to its pass. A
    waypoint repeated in place (merged into the one before) shows its delay."""
    out: dict[int, float] = {}
    last = 0.0
    for j, tp, hold in zip(sources, passes, holds, strict=True):
        if tp is None or not math.isfinite(tp):
            if hold > 0.0:
                out[j] = hold
                last += hold
            continue
        out[j] = tp - last
        last = tp + hold
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--kernel", action="store_true", help="also fly through the kernel")
    args = ap.parse_args()
    for name in RUNS:
        path = _path(name)
        log = parse_log(path)
        try:
            rep = build_replay(log, ReplayOptions(vehicle=M690A, dt_s=0.01))
        except Exception as exc:  # a log the replay refuses: say why
            print(f"\n{name}: not replayed ({exc})")
            continue
        if rep.path_source != "mission":
            print(f"\n{name}: flown as a {rep.path_source}, not a mission "
                  f"({rep.inputs.get('path_reason')}): no legs to compare")
            continue
        mission, vehicle = rep.mission, rep.vehicle
        srcs = [int(s) for s in mission.source_indices] if mission.source_indices is not None \
            else list(range(mission.waypoints_ned_m.shape[0]))
        logged = logged_leg_times(path)
        holds = [0.0] * len(srcs) if mission.hold_s is None else [float(h) for h in mission.hold_s]
        print(f"\n{name}: {log.metadata.firmware}, path {rep.path_source}, model from log "
              f"{vehicle.autopilot.navigation}, speed {mission.cruise_speed_m_s:g} m/s, "
              f"accel {vehicle.autopilot.max_accel_m_s2:g} m/s², radius "
              f"{mission.waypoint_radius_m:g} m")  # fmt: skip
        cols: dict[str, dict[int, float]] = {}
        passes_of: dict[str, dict[int, float]] = {}
        for label, plan in PLANS:
            v = vehicle.with_changes(autopilot=replace(vehicle.autopilot, navigation=label
                                                       if label != "legacy" else
                                                       "arducopter_legacy"))  # fmt: skip
            p = plan(mission, v)
            cols[label] = _leg_times(list(p.waypoint_times_s), srcs, holds)
            passes_of[label] = dict(zip(srcs, (float(x) for x in p.waypoint_times_s),
                                        strict=True))  # fmt: skip
        if args.kernel and any(h > 0.0 for h in holds):
            print("  (not flown through the kernel: a flown pass of a waypoint with a delay "
                  "falls anywhere in the delay, so its legs are not comparable)")
        elif args.kernel:
            flights = [("flown " + vehicle.autopilot.navigation, vehicle)]
            if vehicle.autopilot.navigation != "arducopter":  # the 4.x S-curve as flown too
                flights.append(("flown arducopter", vehicle.with_changes(autopilot=replace(
                    vehicle.autopilot, navigation="arducopter"))))  # fmt: skip
            flights.append(("flown lookahead", vehicle.with_changes(autopilot=replace(
                vehicle.autopilot, navigation="lookahead"))))  # fmt: skip
            for label, v in flights:
                r = simulate(mission, v, rep.wind, SimOptions(dt_s=0.005))
                rows = waypoint_passes(r.series, mission)
                flown = [w["time_s"] if w["time_s"] is not None else math.nan for w in rows]
                cols[label] = _leg_times(flown, srcs, holds)
                passes_of[label] = passes_of["legacy"]  # the same items are delays
        head = f"{'item':>5} {'logged s':>9} " + " ".join(f"{c:>17}" for c in cols)
        print(head)
        errs: dict[str, list[float]] = {c: [] for c in cols}
        for j in srcs:
            lg = logged.get(j)
            cells = []
            for c, d in cols.items():
                val = d.get(j)
                if val is None:
                    cells.append(f"{'-':>17}")
                    continue
                if lg is not None and lg > 0.5 and not math.isfinite(
                        passes_of[c].get(j, math.nan)):  # a delay in place: given, not flown
                    cells.append(f"{val:8.2f} (delay) ")
                elif lg is not None and lg > 0.5:
                    errs[c].append(100.0 * (val / lg - 1.0))
                    cells.append(f"{val:8.2f} ({100.0 * (val / lg - 1.0):+5.0f}%)")
                else:
                    cells.append(f"{val:8.2f}         ")
            print(f"{j:>5} {lg if lg is not None else float('nan'):9.2f} " + " ".join(cells))
        print(f"{'mean |err|':>15} " + " ".join(
            f"{np.mean(np.abs(e)) if e else float('nan'):16.1f}%" for e in errs.values()))


if __name__ == "__main__":
    main()

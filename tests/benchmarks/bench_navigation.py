"""Long survey flown with each navigation model: the lookahead follower, the ArduCopter 4.x
S-curve (with its track scaler and acceleration feed-forward, and each of them off: issue 17's
"as flown" items), ArduCopter before 4.1 (at the pre-4.1 default WPNAV_ACCEL = 1 m/s² and at the
M690A's 2.5 m/s²) and PX4 (its defaults: MPC_ACC_HOR 3 m/s², MPC_JERK_AUTO 4 m/s³).

Prints flight time, energy, final SOC, flown distance and waypoint passes of each
(figures in docs/navigation.md): ``.venv/bin/python tests/benchmarks/bench_navigation.py``;
``--sensitivity`` the planned durations under changes, ``--stop`` the overshoot at a stop with
the track scaler and the acceleration feed-forward on and off, ``--speed`` the wall time of
the long survey at dt 1 ms, ``--radius`` the stop rule (a delay starts once the vehicle is
within WPNAV_RADIUS) with a vehicle that keeps up and a sluggish one; ``--arducopter`` only
the ArduCopter 4.x rows (run it with another checkout's engine first on the path, as
``tests/benchmarks/ab_bits.py`` says, for that checkout's figures).
"""

from __future__ import annotations

import os
import sys
import time
from dataclasses import replace

import numpy as np

from engine import simulate
from engine.api import SimOptions
from engine.mission import MissionSpec
from engine.navigation import plan_arducopter, plan_legacy, plan_px4
from engine.presets import M690A
from engine.reference import LONG_SURVEY, LONG_SURVEY_MEASURED_ENERGY_J, LONG_SURVEY_MEASURED_TIME_S
from engine.vehicle import VehicleParams
from engine.wind import WindSpec


def sensitivity() -> None:
    """Planned durations under changes the paper gives no evidence for (docs only)."""
    mission = LONG_SURVEY.mission
    n = mission.waypoints_ned_m.shape[0]
    stops = replace(mission, hold_s=np.full(n, 0.01))  # a 10 ms delay: a stop at each
    legacy = M690A.with_changes(autopilot=replace(M690A.autopilot,
                                                  navigation="arducopter_legacy",
                                                  max_accel_m_s2=1.0))  # fmt: skip
    ac = M690A.with_changes(autopilot=replace(M690A.autopilot, navigation="arducopter"))
    ac44 = M690A.with_changes(autopilot=replace(ac.autopilot, wp_accel_c_m_s2=2.5))
    print(
        "legacy, stop at every waypoint",
        f"{plan_legacy(stops, legacy).duration_s - 0.01 * n:.1f} s",
    )
    print(
        "arducopter, stop at every waypoint",
        f"{plan_arducopter(stops, ac).duration_s - 0.01 * n:.1f} s",
    )
    print(
        "legacy, WPNAV_SPEED 4.5",
        f"{plan_legacy(replace(mission, cruise_speed_m_s=4.5), legacy).duration_s:.1f} s",
    )
    print("arducopter, WPNAV_ACCEL_C 2.5", f"{plan_arducopter(mission, ac44).duration_s:.2f} s")


def stop() -> None:
    """Overshoot at a stop (the mission of test_a_delay_stops_at_the_waypoint_and_the_kernel_
    follows, dt 2 ms) with the track scaler and the acceleration feed-forward on and off."""
    mission = MissionSpec(np.array([[0, 0, -10.0], [40, 0, -10], [40, 40, -10]]),
                          hold_s=np.array([0.0, 6.0, 0.0]), return_to_start=False,
                          land=False)  # fmt: skip
    for p, ff in ((0.0, False), (0.0, True), (None, False), (None, True)):
        v = M690A.with_changes(autopilot=replace(M690A.autopilot, navigation="arducopter",
                                                 pos_xy_p=p, accel_feedforward=ff))  # fmt: skip
        r = simulate(mission, v, options=SimOptions(dt_s=0.002))
        t, x, y = r.column("time_s"), r.column("x_m"), r.column("y_m")
        first = (t > 5.0) & (t < 30.0) & (np.abs(y) < 1.0)
        ground = np.hypot(r.column("vn_m_s"), r.column("ve_m_s"))
        print(f"pos_xy_p={p} accel_feedforward={ff}: overshoot {x[first].max() - 40.0:.3f} m, "
              f"peak {ground[first].max():.3f} m/s, flight {r.flight_time_s:.2f} s "
              f"(plan {plan_arducopter(mission, v).duration_s:.2f} s)")  # fmt: skip
    # A vehicle that cannot keep up: a 150 m leg at 5 m/s into a 12 m/s headwind.
    leg = MissionSpec(np.array([[0, 0, -10.0], [150, 0, -10]]), takeoff=False,
                      return_to_start=False, land=False)  # fmt: skip
    for p in (None, 0.0):
        v = M690A.with_changes(autopilot=replace(M690A.autopilot, navigation="arducopter",
                                                 pos_xy_p=p))  # fmt: skip
        route = plan_arducopter(leg, v).route
        r = simulate(leg, v, WindSpec(speed_m_s=12.0), options=SimOptions(dt_s=0.005))
        x, k = r.column("x_m"), r.column("leg").astype(int)
        cruise = (x > 40.0) & (x < 110.0)
        print(f"headwind 12 m/s, pos_xy_p={p}: flight {r.flight_time_s:.2f} s "
              f"(plan {plan_arducopter(leg, v).duration_s:.2f} s), ground speed "
              f"{r.column('vn_m_s')[cruise].mean():.2f} m/s, target ahead by "
              f"{(route[k - 1, 0] - x)[cruise].max():.2f}-{(route[k, 0] - x)[cruise].max():.2f} m")


def speed() -> None:
    """Wall time of the long survey at dt 1 ms, lookahead and arducopter, 5 runs each (run it
    on two branches in the same minute to compare)."""
    ac = M690A.with_changes(autopilot=replace(M690A.autopilot, navigation="arducopter"))
    simulate(LONG_SURVEY.mission, M690A, LONG_SURVEY.wind, options=SimOptions(dt_s=0.01))
    for name, v in (("lookahead", M690A), ("arducopter", ac)):
        walls = []
        for _ in range(5):
            t = time.perf_counter()
            simulate(LONG_SURVEY.mission, v, LONG_SURVEY.wind, options=SimOptions(dt_s=0.001))
            walls.append(time.perf_counter() - t)
        print(name, f"dt 1 ms wall min {min(walls):.3f} s median {sorted(walls)[2]:.3f} s",
              f"load {os.getloadavg()[0]:.2f}")


def radius() -> None:
    """The stop rule at a 6 s delay (the mission of test_a_sluggish_vehicle_starts_the_delay_
    inside_the_radius, dt 5 ms): the M690A as it is, and with 2 rad/s rate loops."""
    mission = MissionSpec(np.array([[0, 0, -10.0], [60, 0, -10], [60, 30, -10]]),
                          hold_s=np.array([0.0, 6.0, 0.0]), takeoff=False,
                          return_to_start=False, land=False)  # fmt: skip
    for name, changes in (("M690A", {}), ("rate loops 2 rad/s", {"rate_bandwidth_rad_s": 2.0})):
        v = M690A.with_changes(autopilot=replace(M690A.autopilot, navigation="arducopter",
                                                 **changes))  # fmt: skip
        plan = plan_arducopter(mission, v)
        route = plan.route
        rest = np.flatnonzero(np.all(route[1:, :3] == route[:-1, :3], axis=1)) + 1
        arrival, last = rest[0] - 1, rest[-1]
        r = simulate(mission, v, options=SimOptions(dt_s=0.005))
        t, leg = r.column("time_s"), r.column("leg").astype(int)
        xyz = np.column_stack([r.column("x_m"), r.column("y_m"), r.column("z_m")])
        dist = np.linalg.norm(xyz - np.array([60.0, 0.0, -10.0]), axis=1)
        i_arr = int(np.flatnonzero(leg > arrival)[0])
        i_in = i_arr + int(np.flatnonzero(dist[i_arr:] <= mission.waypoint_radius_m)[0])
        t_leave = float(t[np.flatnonzero(leg > last)[0]])
        print(f"{name}: S-curve at the stop at {t[i_arr]:.1f} s with the vehicle "
              f"{dist[i_arr]:.2f} m away, within the radius at {t[i_in]:.1f} s (waited "
              f"{t[i_in] - t[i_arr]:.1f} s), leaves at {t_leave:.1f} s (delay "
              f"{t_leave - t[i_in]:.1f} s, planned {route[last, 7] - route[arrival, 7]:.1f} s), "
              f"flight {r.flight_time_s:.2f} s (plan {plan.duration_s:.2f} s)")  # fmt: skip


def radius_landing() -> None:
    """The stop rule at the last waypoint before a landing, no delay (the mission of
    test_a_sluggish_vehicle_is_within_the_radius_when_the_landing_starts, dt 5 ms): where
    the vehicle is when the S-curve arrives and when the descent starts."""
    mission = MissionSpec(np.array([[0, 0, -10.0], [60, 0, -10], [60, 30, -10]]),
                          takeoff=False, return_to_start=False, land=True)  # fmt: skip
    for name, changes in (("M690A", {}), ("rate loops 2 rad/s", {"rate_bandwidth_rad_s": 2.0})):
        v = M690A.with_changes(autopilot=replace(M690A.autopilot, navigation="arducopter",
                                                 **changes))  # fmt: skip
        plan = plan_arducopter(mission, v)
        r = simulate(mission, v, options=SimOptions(dt_s=0.005))
        t, row = r.column("time_s"), plan.route[r.column("leg").astype(int)]
        xyz = np.column_stack([r.column("x_m"), r.column("y_m"), r.column("z_m")])
        dist = np.linalg.norm(xyz - np.array([60.0, 30.0, -10.0]), axis=1)
        i_arr = int(np.flatnonzero(row[:, 7] > plan.waypoint_times_s[2])[0])
        i_go = int(np.flatnonzero(row[:, 5] == 3)[0])  # LEG_LAND
        print(f"{name}, stop before the landing: S-curve there at {t[i_arr]:.1f} s with the "
              f"vehicle {dist[i_arr]:.2f} m away, descent from {t[i_go]:.1f} s "
              f"({t[i_go] - t[i_arr]:.1f} s later) {dist[i_go]:.2f} m away, flight "
              f"{r.flight_time_s:.2f} s (plan {plan.duration_s:.2f} s), energy "
              f"{r.energy_j / 1e3:.2f} kJ")  # fmt: skip


def main() -> None:
    if "--radius" in sys.argv:
        radius()
        radius_landing()
        return
    if "--sensitivity" in sys.argv:
        sensitivity()
        return
    if "--stop" in sys.argv:
        stop()
        return
    if "--speed" in sys.argv:
        speed()
        return

    def nav(model: str, **changes: float | bool) -> VehicleParams:
        return M690A.with_changes(autopilot=replace(M690A.autopilot, navigation=model,
                                                    **changes))  # fmt: skip

    ac = nav("arducopter")
    legacy = nav("arducopter_legacy", max_accel_m_s2=1.0)
    legacy_25 = nav("arducopter_legacy")
    px4 = nav("px4", max_accel_m_s2=3.0)
    for name, plan, v in (
        ("arducopter", plan_arducopter, ac),
        ("legacy 1.0", plan_legacy, legacy),
        ("legacy 2.5", plan_legacy, legacy_25),
        ("px4", plan_px4, px4),
    ):
        print("reference duration", name, f"{plan(LONG_SURVEY.mission, v).duration_s:.2f} s")
    runs = (
        ("lookahead", M690A),
        ("arducopter", ac),
        ("arducopter PSC_POSXY_P 1.0", nav("arducopter", pos_xy_p=1.0)),
        ("arducopter on the clock (pos_xy_p 0)", nav("arducopter", pos_xy_p=0.0)),
        ("arducopter scaler, no accel FF", nav("arducopter", accel_feedforward=False)),
        ("arducopter as before (clock, no accel FF)",
         nav("arducopter", pos_xy_p=0.0, accel_feedforward=False)),
        ("legacy WPNAV_ACCEL 1.0", legacy),
        ("px4", px4),
    )
    for name, v in runs:
        if "--arducopter" in sys.argv and not name.startswith("arducopter"):
            continue
        t = time.time()
        r = simulate(LONG_SURVEY.mission, v, LONG_SURVEY.wind)
        s = r.summary()
        legs = [w["leg_time_s"] for w in s["waypoints"] if w["leg_time_s"] is not None]
        dt = 100 * (r.flight_time_s / LONG_SURVEY_MEASURED_TIME_S - 1)
        de = 100 * (r.energy_j / LONG_SURVEY_MEASURED_ENERGY_J - 1)
        print(name, r.outcome, f"time {r.flight_time_s:.2f} s ({dt:+.1f} %)",
              f"energy {r.energy_j / 1e3:.2f} kJ ({de:+.1f} %)",
              f"SOC {r.final_soc_pct:.2f} %", f"flown {s['distance_flown_m']:.0f} m",
              f"passed {len(legs)}/{len(s['waypoints'])} wps, median leg {np.median(legs):.1f} s",
              f"wall {time.time() - t:.0f} s")  # fmt: skip


if __name__ == "__main__":
    main()

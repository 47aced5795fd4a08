"""Mission plans to the engine's :class:`engine.mission.MissionSpec`, and waypoints back to plans.

What is simulated (ArduCopter semantics):

* NAV_TAKEOFF: vertical climb above home to its altitude (its latitude/longitude are ignored,
  as ArduCopter does).
* NAV_WAYPOINT: fly there, hover ``param1`` s.
* NAV_SPLINE_WAYPOINT: the same, flagged in ``MissionSpec.spline``: the ArduCopter 4.x model
  (``navigation="arducopter"``) flies it on a spline; the other models fly it straight (warned).
* NAV_LOITER_TIME: fly there, hover ``param1`` s.
* NAV_LOITER_TURNS: fly there, hover for the time the turns would take, ``turns * 2 pi r / v``
  at the speed in effect ``v`` on the radius ``param3``.
* NAV_LOITER_UNLIM: fly there, hover 0 s and end the mission (it would loiter forever).
* DO_CHANGE_SPEED: ``param2`` m/s on the following legs.
* NAV_RETURN_TO_LAUNCH: return above home and land (``return_to_start`` and ``land``).
* NAV_LAND: at a location, fly there at the current altitude, then land; else land here.

Other commands (DO_JUMP, CONDITION_*, camera and mount commands) are not simulated and are
listed in a warning; items after the end of the mission are ignored with a warning.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from app.missions.geodesy import GeoPoint, flight_ned_to_geodetic, geodetic_to_flight_ned
from app.missions.mission_plan import (
    NAV_COMMANDS,
    AltFrame,
    Cmd,
    MissionFileError,
    MissionItem,
    MissionPlan,
)
from engine import InvalidParameterError, MissionSpec

__all__ = ["ConvertedMission", "convert_plan", "plan_from_waypoints_ned", "spline_warnings",
           "to_mission_spec"]

DEFAULT_SPEED_M_S = 5.0

#: The warning of a NAV_SPLINE_WAYPOINT (after its source), before the vehicle is known;
#: :func:`spline_warnings` makes it the vehicle's.
SPLINE_NOTE = (": spline waypoint flown on a spline by the ArduCopter 4.x model (navigation "
               "'arducopter'); the 'lookahead', 'arducopter_legacy' and 'px4' models fly it as "
               "a straight leg")  # fmt: skip


def spline_warnings(warnings: list[str], navigation: str) -> list[str]:
    """``warnings`` for a vehicle with that navigation model: the spline notes dropped under
    ``"arducopter"`` (it flies them), else each saying the model flies it straight."""
    out = []
    for w in warnings:
        if not w.endswith(SPLINE_NOTE):
            out.append(w)
        elif navigation != "arducopter":
            out.append(f"{w[: -len(SPLINE_NOTE)]}: spline waypoint flown as a straight leg by "
                       f"the '{navigation}' navigation model (only 'arducopter' flies splines)")
    return out


@dataclass(frozen=True)
class ConvertedMission:
    """A mission ready for the engine, with what the conversion assumed or left out."""

    spec: MissionSpec
    warnings: list[str]


@dataclass
class _Route:
    speed_m_s: float
    terrain_amsl_m: float | None
    home: GeoPoint
    points: list[tuple[float, float, float]] = field(default_factory=list)
    speeds: list[float] = field(default_factory=list)
    holds: list[float] = field(default_factory=list)
    sources: list[int] = field(default_factory=list)
    splines: list[bool] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    ignored: list[str] = field(default_factory=list)

    def add(self, point: tuple[float, float, float], hold_s: float, item: MissionItem) -> None:
        self.points.append(point)
        self.speeds.append(self.speed_m_s)
        self.holds.append(hold_s)
        self.sources.append(item.source_index)
        self.splines.append(item.command == Cmd.NAV_SPLINE_WAYPOINT)

    def here(self) -> tuple[float, float, float]:
        return self.points[-1] if self.points else (0.0, 0.0, 0.0)


def to_mission_spec(
    plan: MissionPlan,
    *,
    cruise_speed_m_s: float | None = None,
    terrain_amsl_m: float | None = None,
    return_to_start: bool = True,
    land: bool = True,
    name: str = "mission",
) -> MissionSpec:
    """The engine mission for a plan (see :func:`convert_plan`; warnings dropped)."""
    return convert_plan(
        plan,
        cruise_speed_m_s=cruise_speed_m_s,
        terrain_amsl_m=terrain_amsl_m,
        return_to_start=return_to_start,
        land=land,
        name=name,
    ).spec


def convert_plan(
    plan: MissionPlan,
    *,
    cruise_speed_m_s: float | None = None,
    terrain_amsl_m: float | None = None,
    return_to_start: bool = True,
    land: bool = True,
    name: str = "mission",
) -> ConvertedMission:
    """Convert a plan to an engine mission (semantics in the module docstring).

    Parameters
    ----------
    plan : MissionPlan
        The mission as read from a file.
    cruise_speed_m_s : float, optional
        Speed before any DO_CHANGE_SPEED; default the plan's ``hoverSpeed``, else 5 m/s.
    terrain_amsl_m : float, optional
        Height of the (flat) terrain above mean sea level, needed for terrain-frame altitudes.
    return_to_start, land : bool
        How a mission that ends without RTL, LAND or LOITER_UNLIM ends.
    name : str
        Name of the mission in reports.

    Raises
    ------
    MissionFileError
        No waypoint to fly, a terrain altitude without ``terrain_amsl_m``, a waypoint below
        home, or a value the engine refuses.
    """
    speed = cruise_speed_m_s or plan.hover_speed_m_s or DEFAULT_SPEED_M_S
    route = _Route(speed_m_s=speed, terrain_amsl_m=terrain_amsl_m, home=plan.home)
    route.warnings.extend(plan.warnings)
    end = None
    for k, item in enumerate(plan.items):
        end = _apply(route, item)
        if end is not None:
            rest = len(plan.items) - k - 1
            if rest:
                route.warnings.append(f"{rest} items after {item.source} ({item.name}) ignored")
            break
    if route.ignored:
        route.warnings.append("not simulated: " + ", ".join(route.ignored))
    if end is None:
        route.warnings.append(
            f"the mission has no LAND or RTL: simulated with return_to_start={return_to_start}, "
            f"land={land}"
        )
    elif end == "rtl":
        return_to_start, land = True, True
    elif end == "land":
        return_to_start, land = False, True
    else:
        return_to_start, land = False, False
    if not route.points:
        raise MissionFileError(None, "items", "the mission has no waypoint to fly to")
    return ConvertedMission(_spec(route, return_to_start, land, name), route.warnings)


def _spec(route: _Route, return_to_start: bool, land: bool, name: str) -> MissionSpec:
    try:
        return MissionSpec(
            waypoints_ned_m=np.array(route.points, dtype=np.float64),
            cruise_speed_m_s=route.speeds[0] if route.speeds else route.speed_m_s,
            speeds_m_s=np.array(route.speeds, dtype=np.float64),
            hold_s=np.array(route.holds, dtype=np.float64),
            return_to_start=return_to_start,
            land=land,
            name=name,
            source_indices=np.array(route.sources, dtype=np.int64),
            spline=np.array(route.splines, dtype=bool) if any(route.splines) else None,
        )
    except InvalidParameterError as err:
        raise MissionFileError(None, err.field, err.reason) from None


def _apply(route: _Route, item: MissionItem) -> str | None:
    """Add one item to the route; return how the mission ends here, if it does."""
    cmd = item.command
    if cmd == Cmd.DO_CHANGE_SPEED:
        if item.speed_m_s is not None:
            route.speed_m_s = item.speed_m_s
        return None
    if cmd == Cmd.NAV_RETURN_TO_LAUNCH:
        return "rtl"
    if cmd not in NAV_COMMANDS:
        note = f"{item.name} ({item.source})"
        if cmd == Cmd.DO_JUMP:
            note = f"DO_JUMP ({item.source}, to item {item.params[0]:g}, "
            repeats = "forever" if item.params[1] < 0 else f"{item.params[1]:g} repeats"
            note += f"{repeats}; items are flown once)"
        route.ignored.append(note)
        return None
    n, e, z = _position(route, item)
    if cmd == Cmd.NAV_TAKEOFF:
        route.add((0.0, 0.0, z), 0.0, item)
    elif cmd == Cmd.NAV_LAND:
        if item.has_position:
            route.add((n, e, route.here()[2]), 0.0, item)
        return "land"
    else:
        route.add((n, e, z), _hold_s(route, item), item)
    if cmd == Cmd.NAV_LOITER_UNLIM:
        route.warnings.append(
            f"{item.source}: NAV_LOITER_UNLIM would loiter forever; simulated as 0 s hover "
            "there, and the mission ends there"
        )
        return "loiter"
    return None


def _hold_s(route: _Route, item: MissionItem) -> float:
    if item.command == Cmd.NAV_LOITER_TURNS:
        turns, radius = item.params[0], abs(item.params[2])
        hold = max(turns, 0.0) * 2.0 * math.pi * radius / route.speed_m_s
        route.warnings.append(
            f"{item.source}: NAV_LOITER_TURNS ({turns:g} turns of {radius:g} m) simulated as a "
            f"{hold:.1f} s hover, the time the turns take at {route.speed_m_s:g} m/s"
        )
        return hold
    if item.command == Cmd.NAV_LOITER_TIME:
        route.warnings.append(
            f"{item.source}: NAV_LOITER_TIME simulated as a {item.hold_s:g} s hover at the point"
        )
    if item.command == Cmd.NAV_SPLINE_WAYPOINT:
        route.warnings.append(f"{item.source}{SPLINE_NOTE}")
    return item.hold_s


def _position(route: _Route, item: MissionItem) -> tuple[float, float, float]:
    here = route.here()
    z = here[2] if item.alt_m is None else -_alt_above_home(route, item)
    if z > 0.0:
        raise MissionFileError(
            item.source_line,
            "alt_m" if item.source_line is not None else f"{item.source}.alt_m",
            f"{item.alt_m:g} m ({item.alt_frame}) is {z:.1f} m below home "
            f"({route.home.alt_m:g} m AMSL): the vehicle would fly into the ground",
        )
    if not item.has_position:
        return here[0], here[1], z
    assert item.lat_deg is not None and item.lon_deg is not None
    ned = geodetic_to_flight_ned(item.lat_deg, item.lon_deg, route.home.alt_m - z, home=route.home)
    return float(ned[0, 0]), float(ned[0, 1]), z


def _alt_above_home(route: _Route, item: MissionItem) -> float:
    assert item.alt_m is not None
    if item.alt_frame is AltFrame.RELATIVE:
        return item.alt_m
    if item.alt_frame is AltFrame.AMSL:
        return item.alt_m - route.home.alt_m
    if route.terrain_amsl_m is None:
        raise MissionFileError(
            item.source_line,
            "terrain_amsl_m" if item.source_line is not None else f"{item.source}.frame",
            f"{item.source}: the altitude is above terrain (frame {item.frame}); give the "
            "terrain height (terrain_amsl_m) to simulate it",
        )
    return route.terrain_amsl_m + item.alt_m - route.home.alt_m


def plan_from_waypoints_ned(
    waypoints_ned_m: ArrayLike,
    *,
    home: GeoPoint,
    speeds_m_s: Sequence[float] | None = None,
    hold_s: Sequence[float] | None = None,
    takeoff: bool = True,
    end: str = "rtl",
) -> MissionPlan:
    """A plan flying NED waypoints (e.g. a generated survey) from ``home``, to write to a file.

    Parameters
    ----------
    waypoints_ned_m : array_like(float), shape (n, 3)
        Waypoints in the engine frame (z = -altitude above home).
    home : GeoPoint
        Home position.
    speeds_m_s, hold_s : sequence of float, optional
        Per-waypoint leg speed (a DO_CHANGE_SPEED is written where it changes) and hold time.
    takeoff : bool
        Start with a NAV_TAKEOFF to the first waypoint's altitude.
    end : {"rtl", "land", "none"}
        End with NAV_RETURN_TO_LAUNCH, NAV_LAND at the last point, or nothing.
    """
    wps = np.asarray(waypoints_ned_m, dtype=np.float64).reshape(-1, 3)
    lat, lon, _ = flight_ned_to_geodetic(wps, home=home)
    rel = (-wps[:, 2]).tolist()
    nan4 = (0.0, 0.0, 0.0, math.nan)
    items: list[MissionItem] = []

    def add(cmd: int, params: tuple[float, float, float, float], pos: tuple[float, ...]) -> None:
        la, lo, alt = pos if len(pos) == 3 else (None, None, pos[0] if pos else None)
        items.append(
            MissionItem(
                cmd,
                3 if cmd in NAV_COMMANDS else 2,
                params,
                la,
                lo,
                alt,
                AltFrame.RELATIVE,
                f"item {len(items) + 1}",
                None,
                len(items) + 1,
            )
        )

    if takeoff:
        add(Cmd.NAV_TAKEOFF, nan4, (rel[0],))
    speed = None
    for i in range(len(wps)):
        if speeds_m_s is not None and speeds_m_s[i] != speed:
            speed = speeds_m_s[i]
            add(Cmd.DO_CHANGE_SPEED, (1.0, speed, -1.0, 0.0), ())
        hold = 0.0 if hold_s is None else float(hold_s[i])
        add(Cmd.NAV_WAYPOINT, (hold, 0.0, 0.0, math.nan), (lat[i], lon[i], rel[i]))
    if end == "rtl":
        add(Cmd.NAV_RETURN_TO_LAUNCH, (0.0, 0.0, 0.0, 0.0), ())
    elif end == "land":
        add(Cmd.NAV_LAND, nan4, ())
    elif end != "none":
        raise ValueError(f"end: {end!r} is not 'rtl', 'land' or 'none'")
    return MissionPlan(home=home, items=items, source_format="generated")

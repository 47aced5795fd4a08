"""Missions as the engine sees them: waypoints in a local NED frame at the home point.

File formats, geodesy and survey areas are converted to a :class:`MissionSpec` by the callers
(``app.missions``); the engine only knows metres in NED, with z positive *down* (a waypoint 30 m
above home has ``z = -30``).

The flown route is built from the spec by :func:`build_route`:

1. vertical take-off from home (0, 0, 0) to the first waypoint's altitude (paper §2.5),
2. the waypoints in order, each reached within ``waypoint_radius_m`` (2 m in the paper), with an
   optional hold (loiter) time at each,
3. if ``return_to_start``: back to the point above home at the last waypoint's altitude,
4. if ``land``: a vertical descent to the ground (z = 0) below the last point.

A *timed* mission (``times_s`` given) is a reference in time rather than a chase of waypoints:
the vehicle is to be at each waypoint at its time (s from the start at home, t = 0), and the
guidance follows a setpoint moving along the legs at their times, with the legs' velocity as
feed-forward (``engine.core.guidance.guide_timed``). A hover is a waypoint repeated at a later
time. Its route has the same rows without the synthesised take-off climb, return or descent:
the times say how the vehicle leaves the ground and comes back to it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from engine import _codec as c
from engine.errors import InvalidParameterError

__all__ = ["ROUTE_COLUMNS", "MissionSpec", "build_route"]

#: Columns of the route array handed to the kernel, one row per route point.
#: ``speed_m_s`` is the horizontal speed limit on the leg *ending* at that point (on a timed
#: route the limit of the correction added to the feed-forward), ``hold_s`` the time to hover at
#: the point once it is reached, ``kind`` a :data:`LEG_KINDS` code, ``time_s`` the time the
#: vehicle is to be at the point (NaN on every row of an untimed route).
ROUTE_COLUMNS = ("x_m", "y_m", "z_m", "speed_m_s", "hold_s", "kind", "source_index", "time_s")

#: Leg kinds recorded in the route (and so in the output's ``leg`` column).
LEG_TAKEOFF, LEG_WAYPOINT, LEG_RETURN, LEG_LAND = 0, 1, 2, 3
LEG_KINDS = {
    LEG_TAKEOFF: "takeoff",
    LEG_WAYPOINT: "waypoint",
    LEG_RETURN: "return",
    LEG_LAND: "land",
}

MAX_WAYPOINTS = 10_000


@dataclass(frozen=True)
class MissionSpec:
    """A mission: waypoints to visit in a local NED frame whose origin is the home point.

    Parameters
    ----------
    waypoints_ned_m : ndarray(float, ndim=2), shape (n, 3)
        North, east, down coordinates (m) of the waypoints, in flight order, excluding home.
    cruise_speed_m_s : float
        Horizontal speed limit (m/s) on every leg without a speed of its own.
    speeds_m_s : ndarray(float, ndim=1), shape (n,), optional
        Horizontal speed limit for the leg ending at each waypoint (NaN: the cruise speed).
        Mission files set these with DO_CHANGE_SPEED.
    hold_s : ndarray(float, ndim=1), shape (n,), optional
        Hover time (s) at each waypoint once reached (NAV_LOITER_TIME, WPL ``param1`` delay).
    waypoint_radius_m : float
        A waypoint counts as reached within this 3-D distance (m); 2 m in the paper.
    lookahead_m : float
        Distance (m) of the carrot point ahead of the vehicle along the leg.
    takeoff : bool
        Start on the ground at home and climb vertically to the first waypoint's altitude.
    return_to_start : bool
        After the last waypoint, fly back above home at the last waypoint's altitude.
    land : bool
        End with a vertical descent to the ground below the last point.
    name : str
        Free text used in reports.
    times_s : ndarray(float, ndim=1), shape (n,), optional
        A timed mission (module docstring): the time (s) to be at each waypoint, strictly
        increasing, from the start at home (t = 0; the first time is then > 0). Needs
        ``return_to_start=False`` and no ``hold_s``; with ``land`` the last waypoint is the
        touch-down point, on the ground (z = 0). The leg speeds limit the correction toward
        the moving setpoint, on top of the legs' own velocity.
    spline : ndarray(bool, ndim=1), shape (n,), optional
        True where the leg ending at the waypoint is a spline (NAV_SPLINE_WAYPOINT): the
        ArduCopter 4.x model flies it on a cubic Hermite curve (:mod:`engine.spline`); the
        other models fly it straight. Not with ``times_s``.
    """

    waypoints_ned_m: NDArray[np.float64]
    cruise_speed_m_s: float = 5.0
    speeds_m_s: NDArray[np.float64] | None = None
    hold_s: NDArray[np.float64] | None = None
    waypoint_radius_m: float = 2.0
    lookahead_m: float = 8.0
    takeoff: bool = True
    return_to_start: bool = True
    land: bool = True
    name: str = "mission"
    #: Index of each waypoint in the source file (for per-item reports); defaults to 0..n-1.
    source_indices: NDArray[np.int64] | None = field(default=None)
    times_s: NDArray[np.float64] | None = None
    spline: NDArray[np.bool_] | None = None

    def __post_init__(self) -> None:
        wps = np.asarray(self.waypoints_ned_m, dtype=np.float64)
        if wps.ndim != 2 or wps.shape[1] != 3:
            raise InvalidParameterError(
                "waypoints_ned_m", f"must have shape (n, 3), got {wps.shape}"
            )
        n = wps.shape[0]
        if n == 0:
            raise InvalidParameterError("waypoints_ned_m", "needs at least one waypoint")
        if n > MAX_WAYPOINTS:
            raise InvalidParameterError(
                "waypoints_ned_m", f"has {n} waypoints, more than the limit of {MAX_WAYPOINTS}"
            )
        bad = np.argwhere(~np.isfinite(wps))
        if bad.size:
            i, j = bad[0]
            raise InvalidParameterError(f"waypoints_ned_m[{i}][{j}]", "is not a finite number")
        above = np.flatnonzero(wps[:, 2] > 0.0)
        if above.size:
            raise InvalidParameterError(
                f"waypoints_ned_m[{above[0]}][2]",
                "is below the ground (z is down: a waypoint 30 m up has z = -30)",
            )
        object.__setattr__(self, "waypoints_ned_m", wps)
        _positive(self.cruise_speed_m_s, "cruise_speed_m_s", upper=30.0)
        _positive(self.waypoint_radius_m, "waypoint_radius_m", upper=100.0)
        _positive(self.lookahead_m, "lookahead_m", upper=500.0)
        for name in ("speeds_m_s", "hold_s"):
            values = getattr(self, name)
            if values is None:
                continue
            arr = np.asarray(values, dtype=np.float64)
            if arr.shape != (n,):
                raise InvalidParameterError(name, f"must have shape ({n},), got {arr.shape}")
            for i, v in enumerate(arr):
                if name == "speeds_m_s" and np.isnan(v):
                    continue
                if not np.isfinite(v) or v < 0.0 or (name == "speeds_m_s" and v == 0.0):
                    raise InvalidParameterError(f"{name}[{i}]", f"must be positive, got {v}")
                if name == "speeds_m_s" and v > 30.0:
                    raise InvalidParameterError(f"{name}[{i}]", f"{v} m/s is over 30 m/s")
            object.__setattr__(self, name, arr)
        if self.source_indices is not None:
            idx = np.asarray(self.source_indices, dtype=np.int64)
            if idx.shape != (n,):
                raise InvalidParameterError("source_indices", f"must have shape ({n},)")
            object.__setattr__(self, "source_indices", idx)
        if self.spline is not None:
            object.__setattr__(self, "spline", self._checked_spline(n))
        if self.times_s is not None:
            object.__setattr__(self, "times_s", self._checked_times(wps))
        # All waypoints at one point (the cheap test first): the route may be that point alone,
        # e.g. one waypoint at home on the ground, which has no leg to fly.
        elif not np.any(np.abs(wps - wps[0]) > 1e-9) and build_route(self).shape[0] < 2:
            raise InvalidParameterError("waypoints_ned_m", "the mission has no leg to fly: its "
                                        "waypoints are all at the start point, on the ground")

    def to_dict(self) -> dict[str, Any]:
        """Every field as JSON-safe values: arrays as lists, NaN speeds ("the cruise speed")
        as None."""
        return {
            "waypoints_ned_m": c.floats(self.waypoints_ned_m),
            "cruise_speed_m_s": float(self.cruise_speed_m_s),
            "speeds_m_s": c.floats(self.speeds_m_s),
            "hold_s": c.floats(self.hold_s),
            "waypoint_radius_m": float(self.waypoint_radius_m),
            "lookahead_m": float(self.lookahead_m),
            "takeoff": bool(self.takeoff),
            "return_to_start": bool(self.return_to_start),
            "land": bool(self.land),
            "name": str(self.name),
            "source_indices": c.floats(self.source_indices),
            "times_s": c.floats(self.times_s),
            "spline": None if self.spline is None else [bool(v) for v in self.spline],
        }

    @classmethod
    def from_dict(cls, data: Any) -> MissionSpec:
        """Build from :meth:`to_dict` output (``waypoints_ned_m`` required; a missing key takes
        its default, an unknown or ill-typed one is refused naming it)."""
        d = c.known(cls, data, "", whole="mission")
        if "waypoints_ned_m" not in d:
            raise InvalidParameterError("waypoints_ned_m", "is required")
        values: dict[str, Any] = {"waypoints_ned_m": c.array(d, "waypoints_ned_m", "", ndim=2)}
        if values["waypoints_ned_m"] is None:
            raise InvalidParameterError("waypoints_ned_m", "is required")
        for key in ("cruise_speed_m_s", "waypoint_radius_m", "lookahead_m"):
            if key in d:
                values[key] = c.number(d, key, "")
        for key in ("speeds_m_s", "hold_s", "times_s"):
            if key in d:
                values[key] = c.array(d, key, "")
        if "source_indices" in d:
            values["source_indices"] = c.array(d, "source_indices", "", integer=True)
        for key in ("takeoff", "return_to_start", "land"):
            if key in d:
                values[key] = c.flag(d, key, "")
        if d.get("spline") is not None:
            if not isinstance(d["spline"], list | tuple):
                raise InvalidParameterError("spline", "must be a list of true/false")
            for i, v in enumerate(d["spline"]):
                if not isinstance(v, bool):
                    raise InvalidParameterError(f"spline[{i}]", f"must be true or false, got {v!r}")
            values["spline"] = np.array(d["spline"], dtype=bool)
        if "name" in d:
            if not isinstance(d["name"], str):
                raise InvalidParameterError("name", "must be a string")
            values["name"] = d["name"]
        return cls(**values)

    def _checked_spline(self, n: int) -> NDArray[np.bool_]:
        raw = self.spline
        arr = np.asarray(raw)
        if arr.shape != (n,):
            raise InvalidParameterError("spline", f"must have shape ({n},), got {arr.shape}")
        for i, v in enumerate(arr.tolist()):
            if not isinstance(v, bool | int) or v not in (0, 1):
                raise InvalidParameterError(f"spline[{i}]", f"must be true or false, got {v!r}")
        if self.times_s is not None and arr.astype(bool).any():
            raise InvalidParameterError("spline", "a timed mission has no spline legs")
        return arr.astype(bool)

    def _checked_times(self, wps: NDArray[np.float64]) -> NDArray[np.float64]:
        times = np.asarray(self.times_s, dtype=np.float64)
        n = wps.shape[0]
        if times.shape != (n,):
            raise InvalidParameterError("times_s", f"must have shape ({n},), got {times.shape}")
        for i, v in enumerate(times):
            if not np.isfinite(v) or v < 0.0 or v > 86_400.0:
                raise InvalidParameterError(f"times_s[{i}]", f"must be in [0, 86400] s, got {v}")
            previous = 0.0 if i == 0 else times[i - 1]
            if (i > 0 or self.takeoff) and not v > previous:
                raise InvalidParameterError(f"times_s[{i}]",
                                            f"must be after the previous time ({previous:g} s)")
        if self.return_to_start:
            raise InvalidParameterError("return_to_start",
                                        "a timed mission ends at its last time: must be false")
        if self.hold_s is not None and np.any(self.hold_s > 0.0):
            raise InvalidParameterError("hold_s", "a timed mission hovers by repeating a "
                                        "waypoint at a later time: must be zero")  # fmt: skip
        if self.land and wps[-1, 2] != 0.0:
            raise InvalidParameterError(f"waypoints_ned_m[{n - 1}][2]",
                                        "a timed mission that lands ends on the ground (z = 0)")
        return times


def _positive(value: float, name: str, *, upper: float) -> None:
    if not np.isfinite(value) or value <= 0.0:
        raise InvalidParameterError(name, f"must be a positive number, got {value}")
    if value > upper:
        raise InvalidParameterError(name, f"{value} is over the limit of {upper}")


def build_route(mission: MissionSpec) -> NDArray[np.float64]:
    """Expand a mission into the route the kernel follows (see the module docstring).

    Returns
    -------
    ndarray(float, ndim=2), shape (m, len(ROUTE_COLUMNS))
        Row 0 is the start point (home on the ground, or the first waypoint when there is no
        take-off); each following row ends one leg.
    """
    if mission.times_s is not None:
        return _timed_route(mission)
    wps = mission.waypoints_ned_m
    n = wps.shape[0]
    speeds = np.full(n, mission.cruise_speed_m_s)
    if mission.speeds_m_s is not None:
        given = ~np.isnan(mission.speeds_m_s)
        speeds[given] = mission.speeds_m_s[given]
    hold = np.zeros(n) if mission.hold_s is None else mission.hold_s
    src = np.arange(n) if mission.source_indices is None else mission.source_indices
    rows: list[tuple[float, float, float, float, float, float, float]] = []
    cruise = mission.cruise_speed_m_s
    if mission.takeoff:
        rows.append((0.0, 0.0, 0.0, cruise, 0.0, LEG_TAKEOFF, -1))
        rows.append((0.0, 0.0, wps[0, 2], cruise, 0.0, LEG_TAKEOFF, -1))
    for i in range(n):
        kind = LEG_WAYPOINT if rows else LEG_TAKEOFF
        rows.append((wps[i, 0], wps[i, 1], wps[i, 2], speeds[i], hold[i], kind, src[i]))
    last = rows[-1]
    if mission.return_to_start:
        rows.append((0.0, 0.0, last[2], speeds[-1], 0.0, LEG_RETURN, -1))
    if mission.land:
        x, y, z = rows[-1][:3]
        if z < 0.0:
            rows.append((x, y, 0.0, speeds[-1], 0.0, LEG_LAND, -1))
    # Drop consecutive duplicates (e.g. a first waypoint straight above home).
    out = [rows[0]]
    for row in rows[1:]:
        if np.hypot(np.hypot(row[0] - out[-1][0], row[1] - out[-1][1]), row[2] - out[-1][2]) > 1e-9:
            out.append(row)
        elif row[4] > 0.0:
            out[-1] = (*out[-1][:4], out[-1][4] + row[4], *out[-1][5:])
    route = np.array(out, dtype=np.float64)
    return np.column_stack([route, np.full(route.shape[0], np.nan)])


def _timed_route(mission: MissionSpec) -> NDArray[np.float64]:
    """The route of a timed mission: home at t = 0 (with ``takeoff``), then the waypoints."""
    assert mission.times_s is not None
    wps, times = mission.waypoints_ned_m, mission.times_s
    n = wps.shape[0]
    speeds = np.full(n, mission.cruise_speed_m_s)
    if mission.speeds_m_s is not None:
        given = ~np.isnan(mission.speeds_m_s)
        speeds[given] = mission.speeds_m_s[given]
    src = np.arange(n) if mission.source_indices is None else mission.source_indices
    kinds = np.full(n, float(LEG_WAYPOINT))
    if mission.land:
        kinds[-1] = LEG_LAND
    rows = np.column_stack([wps, speeds, np.zeros(n), kinds, src, times])
    if mission.takeoff:
        home = np.array([[0.0, 0.0, 0.0, mission.cruise_speed_m_s, 0.0, LEG_TAKEOFF, -1, 0.0]])
        rows = np.vstack([home, rows])
    return np.asarray(rows, dtype=np.float64)

"""The intermediate form shared by every mission file reader and writer.

A :class:`MissionPlan` is a home position plus the file's items in order, each with its MAVLink
command, position, altitude frame and parameters, and where it came from in the file.
:mod:`app.missions.convert` turns a plan into the engine's :class:`engine.mission.MissionSpec`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum

from app.missions.geodesy import GeoPoint

__all__ = [
    "COMMAND_NAMES",
    "DEFAULT_MAX_ITEMS",
    "NAV_COMMANDS",
    "AltFrame",
    "Cmd",
    "MissionFileError",
    "MissionItem",
    "MissionPlan",
    "alt_frame_of",
    "check_lat_lon",
]

#: Files with more items than this are refused (readers take a ``max_items`` argument).
DEFAULT_MAX_ITEMS = 10_000


class MissionFileError(Exception):
    """A mission file cannot be read or flown.

    Parameters
    ----------
    line : int or None
        1-based line of the file (WPL), or None where lines do not apply (JSON items are named
        in ``field``, e.g. ``"mission.items[3]"``).
    field : str
        The offending field.
    reason : str
        What is wrong, in words a user can act on.
    """

    def __init__(self, line: int | None, field: str, reason: str) -> None:
        where = f"line {line}: " if line is not None else ""
        super().__init__(f"{where}{field}: {reason}")
        self.line = line
        self.field = field
        self.reason = reason


class Cmd:
    """MAVLink ``MAV_CMD`` numbers the converter acts on."""

    NAV_WAYPOINT = 16
    NAV_LOITER_UNLIM = 17
    NAV_LOITER_TURNS = 18
    NAV_LOITER_TIME = 19
    NAV_RETURN_TO_LAUNCH = 20
    NAV_LAND = 21
    NAV_TAKEOFF = 22
    NAV_SPLINE_WAYPOINT = 82
    DO_JUMP = 177
    DO_CHANGE_SPEED = 178


#: Commands whose x/y/z are a position to fly to (x, y of 0, 0 meaning "here").
NAV_COMMANDS = frozenset({16, 17, 18, 19, 21, 22, 82})

#: Names used in warnings and errors.
COMMAND_NAMES = {
    16: "NAV_WAYPOINT",
    17: "NAV_LOITER_UNLIM",
    18: "NAV_LOITER_TURNS",
    19: "NAV_LOITER_TIME",
    20: "NAV_RETURN_TO_LAUNCH",
    21: "NAV_LAND",
    22: "NAV_TAKEOFF",
    82: "NAV_SPLINE_WAYPOINT",
    112: "CONDITION_DELAY",
    113: "CONDITION_CHANGE_ALT",
    114: "CONDITION_DISTANCE",
    115: "CONDITION_YAW",
    177: "DO_JUMP",
    178: "DO_CHANGE_SPEED",
    189: "DO_LAND_START",
    201: "DO_SET_ROI",
    205: "DO_MOUNT_CONTROL",
    206: "DO_SET_CAM_TRIGG_DIST",
    208: "DO_PARACHUTE",
    530: "SET_CAMERA_MODE",
}


class AltFrame(StrEnum):
    """What an item's altitude is measured from."""

    #: Above mean sea level (MAV_FRAME_GLOBAL 0, GLOBAL_INT 5).
    AMSL = "amsl"
    #: Above home (MAV_FRAME_GLOBAL_RELATIVE_ALT 3, its _INT variant 6; also frame 2).
    RELATIVE = "relative"
    #: Above the terrain below the item (MAV_FRAME_GLOBAL_TERRAIN_ALT 10, _INT 11).
    TERRAIN = "terrain"


_ALT_FRAMES = {
    0: AltFrame.AMSL,
    5: AltFrame.AMSL,
    3: AltFrame.RELATIVE,
    6: AltFrame.RELATIVE,
    10: AltFrame.TERRAIN,
    11: AltFrame.TERRAIN,
}


def alt_frame_of(frame: int, command: int) -> AltFrame | None:
    """The altitude frame of a MAV_FRAME number; None if a NAV command cannot use it."""
    if frame in _ALT_FRAMES:
        return _ALT_FRAMES[frame]
    return None if command in NAV_COMMANDS else AltFrame.RELATIVE


@dataclass(frozen=True)
class MissionItem:
    """One mission item.

    Parameters
    ----------
    command : int
        MAVLink ``MAV_CMD`` number.
    frame : int
        MAVLink ``MAV_FRAME`` number as written in the file (made consistent with
        ``alt_frame`` by the readers).
    params : tuple of 4 float
        ``param1``-``param4`` (NaN where the file has null).
    lat_deg, lon_deg : float or None
        Position (degrees); None for "the current position" (0, 0 in the file) or no position.
    alt_m : float or None
        Altitude (m) in ``alt_frame``; None where the file has none.
    alt_frame : AltFrame
        What ``alt_m`` is measured from.
    source : str
        Where the item is in the file, for messages (``"line 5"``, ``"mission.items[3]"``).
    source_line : int or None
        1-based line in the file (WPL), else None.
    source_index : int
        Sequence number in the file (WPL) or index of the top-level item (.plan).
    """

    command: int
    frame: int
    params: tuple[float, float, float, float]
    lat_deg: float | None
    lon_deg: float | None
    alt_m: float | None
    alt_frame: AltFrame
    source: str = ""
    source_line: int | None = None
    source_index: int = 0

    @property
    def name(self) -> str:
        """Command name, e.g. ``"NAV_WAYPOINT"`` (or ``"MAV_CMD 1234"``)."""
        return COMMAND_NAMES.get(self.command, f"MAV_CMD {self.command}")

    @property
    def has_position(self) -> bool:
        """True where the item gives a latitude and longitude."""
        return self.lat_deg is not None and self.lon_deg is not None

    @property
    def hold_s(self) -> float:
        """Hover time (s) at the item: ``param1`` of NAV_WAYPOINT and NAV_LOITER_TIME."""
        if self.command in (Cmd.NAV_WAYPOINT, Cmd.NAV_LOITER_TIME):
            p1 = self.params[0]
            return p1 if math.isfinite(p1) and p1 > 0.0 else 0.0
        return 0.0

    @property
    def speed_m_s(self) -> float | None:
        """New horizontal speed (m/s) of a DO_CHANGE_SPEED (``param2``; -1: unchanged)."""
        if self.command == Cmd.DO_CHANGE_SPEED:
            p2 = self.params[1]
            return p2 if math.isfinite(p2) and p2 > 0.0 else None
        return None


@dataclass
class MissionPlan:
    """A mission as read from (or to be written to) a ground-control file.

    Parameters
    ----------
    home : GeoPoint
        Home position; its altitude is above mean sea level.
    items : list of MissionItem
        The items in file order (home excluded).
    cruise_speed_m_s, hover_speed_m_s : float or None
        The .plan file's ``cruiseSpeed`` (fixed-wing) and ``hoverSpeed`` (multirotor), if any.
    warnings : list of str
        What the reader could not represent or had to assume.
    source_format : str
        ``"wpl"``, ``"plan"``, ``"json"`` or ``"generated"``.
    """

    home: GeoPoint
    items: list[MissionItem]
    cruise_speed_m_s: float | None = None
    hover_speed_m_s: float | None = None
    warnings: list[str] = field(default_factory=list)
    source_format: str = ""


def check_lat_lon(lat: float, lon: float, *, line: int | None, where: str) -> None:
    """Refuse a non-finite or out-of-range latitude/longitude, naming where it is."""
    for name, value, limit in (("latitude", lat, 90.0), ("longitude", lon, 180.0)):
        if not math.isfinite(value):
            raise MissionFileError(line, where, f"{name} is not a number ({value})")
        if abs(value) > limit:
            raise MissionFileError(line, where, f"{name} {value} is outside [-{limit}, {limit}]")

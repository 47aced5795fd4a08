"""Read any supported mission file, and the plain JSON waypoint format.

:func:`read_mission_text` recognises the format from the content: ``QGC WPL 110`` text
(:mod:`app.missions.wpl`), QGroundControl ``.plan`` JSON (:mod:`app.missions.plan`) or the
plain JSON waypoint list below; anything else is refused.

Plain JSON (``"fileType": "mission-energy-waypoints"``, ``"version": 1``)::

    {"fileType": "mission-energy-waypoints", "version": 1,
     "home": {"lat_deg": 47.39, "lon_deg": 8.54, "alt_m": 488.0},
     "speed_m_s": 5.0,
     "end": "rtl",
     "waypoints": [{"lat_deg": 47.391, "lon_deg": 8.541, "alt_m": 30.0, "hold_s": 2.0},
                   {"north_m": 100.0, "east_m": 0.0, "down_m": -30.0, "speed_m_s": 8.0}]}

Waypoint altitudes are above home; a waypoint gives either ``lat_deg``/``lon_deg``/``alt_m``
or ``north_m``/``east_m``/``down_m`` (local NED at home, z down). ``home`` may be left out only
when every waypoint is in NED (it is then placed at 0°N 0°E, with a warning). ``end`` is
``"rtl"`` (default), ``"land"`` or ``"none"``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from app.missions.convert import plan_from_waypoints_ned
from app.missions.geodesy import GeoPoint, geodetic_to_flight_ned
from app.missions.mission_plan import (
    DEFAULT_MAX_ITEMS,
    AltFrame,
    Cmd,
    MissionFileError,
    MissionPlan,
)
from app.missions.plan import parse_plan
from app.missions.wpl import WPL_HEADER, read_wpl

__all__ = [
    "WAYPOINTS_FILE_TYPE",
    "parse_waypoints_json",
    "read_mission_file",
    "read_mission_text",
    "write_waypoints_json",
]

WAYPOINTS_FILE_TYPE = "mission-energy-waypoints"
#: Files larger than this are refused before parsing.
MAX_FILE_BYTES = 20_000_000


def read_mission_file(
    path: str | Path, *, home: GeoPoint | None = None, max_items: int = DEFAULT_MAX_ITEMS
) -> MissionPlan:
    """Read a mission file of any supported format (see :func:`read_mission_text`)."""
    raw = Path(path).read_bytes()
    if len(raw) > MAX_FILE_BYTES:
        raise MissionFileError(None, "file", f"{len(raw)} bytes, over {MAX_FILE_BYTES}")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise MissionFileError(None, "file", f"is not UTF-8 text ({err.reason})") from None
    return read_mission_text(text, home=home, max_items=max_items)


def read_mission_text(
    text: str, *, home: GeoPoint | None = None, max_items: int = DEFAULT_MAX_ITEMS
) -> MissionPlan:
    """Read a mission from its text, recognising the format.

    Parameters
    ----------
    text : str
        File content.
    home : GeoPoint, optional
        Home position for WPL files without a home row.
    max_items : int
        Refuse files with more items.

    Raises
    ------
    MissionFileError
        Empty or unrecognised content, or any error of the format's reader.
    """
    stripped = text.lstrip("\ufeff \t\r\n")
    if not stripped:
        raise MissionFileError(None, "file", "is empty")
    if stripped.startswith("QGC WPL"):
        return read_wpl(stripped, home=home, max_items=max_items)
    if not stripped.startswith(("{", "[")):
        raise MissionFileError(
            1, "file", f"not a mission file (expected {WPL_HEADER!r} or a JSON object)"
        )
    try:
        doc = json.loads(stripped)
    except json.JSONDecodeError as err:
        raise MissionFileError(err.lineno, "json", err.msg) from None
    kind = doc.get("fileType") if isinstance(doc, dict) else None
    if kind == "Plan":
        return parse_plan(doc, max_items=max_items)
    if kind == WAYPOINTS_FILE_TYPE:
        return parse_waypoints_json(doc, max_items=max_items)
    raise MissionFileError(
        None,
        "fileType",
        f"unknown JSON schema (fileType {kind!r}); expected 'Plan' or {WAYPOINTS_FILE_TYPE!r}",
    )


def parse_waypoints_json(doc: dict[str, Any], *, max_items: int = DEFAULT_MAX_ITEMS) -> MissionPlan:
    """Build a plan from a decoded plain JSON waypoint document (module docstring)."""
    if doc.get("version") != 1:
        raise MissionFileError(None, "version", f"{doc.get('version')!r}, only version 1 is read")
    wps = doc.get("waypoints")
    if not isinstance(wps, list) or not wps:
        raise MissionFileError(None, "waypoints", "must be a non-empty list")
    if len(wps) > max_items:
        raise MissionFileError(None, "waypoints", f"{len(wps)}, over the limit of {max_items}")
    warnings: list[str] = []
    home = _json_home(doc.get("home"), wps, warnings)
    ned = np.array([_json_ned(wp, i, home) for i, wp in enumerate(wps)])
    speed = doc.get("speed_m_s")
    speeds = [_field(wp, "speed_m_s", i, speed) for i, wp in enumerate(wps)]
    holds = [_field(wp, "hold_s", i, 0.0) for i, wp in enumerate(wps)]
    plan = plan_from_waypoints_ned(
        ned,
        home=home,
        speeds_m_s=None if all(s is None for s in speeds) else speeds,
        hold_s=holds,
        takeoff=True,
        end=str(doc.get("end", "rtl")),
    )
    plan.source_format, plan.warnings = "json", warnings
    return plan


def write_waypoints_json(plan: MissionPlan) -> str:
    """Write the plan's waypoints (lat/lon, altitude above home) as plain JSON."""
    h = plan.home
    out: list[dict[str, Any]] = []
    speed = None
    end = "none"
    for item in plan.items:
        if item.command == Cmd.DO_CHANGE_SPEED:
            speed = item.speed_m_s or speed
        elif item.command in (Cmd.NAV_RETURN_TO_LAUNCH, Cmd.NAV_LAND):
            end = "rtl" if item.command == Cmd.NAV_RETURN_TO_LAUNCH else "land"
            break
        elif item.has_position and item.command != Cmd.NAV_TAKEOFF:
            alt = item.alt_m or 0.0
            if item.alt_frame is AltFrame.AMSL:
                alt -= h.alt_m
            elif item.alt_frame is AltFrame.TERRAIN:
                raise MissionFileError(item.source_line, item.source, "terrain altitude")
            wp = {
                "lat_deg": item.lat_deg,
                "lon_deg": item.lon_deg,
                "alt_m": alt,
                "hold_s": item.hold_s,
            }
            out.append(wp | ({"speed_m_s": speed} if speed is not None else {}))
    doc = {
        "fileType": WAYPOINTS_FILE_TYPE,
        "version": 1,
        "home": {"lat_deg": h.lat_deg, "lon_deg": h.lon_deg, "alt_m": h.alt_m},
        "end": end,
        "waypoints": out,
    }
    return json.dumps(doc, indent=2) + "\n"


def _json_home(value: Any, wps: list[Any], warnings: list[str]) -> GeoPoint:
    if value is None:
        if all(isinstance(wp, dict) and "north_m" in wp for wp in wps):
            warnings.append("no home given: the NED waypoints are placed at 0°N 0°E, 0 m")
            return GeoPoint(0.0, 0.0, 0.0)
        raise MissionFileError(None, "home", "is required for latitude/longitude waypoints")
    if not isinstance(value, dict):
        raise MissionFileError(None, "home", "must be an object with lat_deg, lon_deg, alt_m")
    try:
        return GeoPoint(
            _number(value.get("lat_deg"), "home.lat_deg"),
            _number(value.get("lon_deg"), "home.lon_deg"),
            _number(value.get("alt_m", 0.0), "home.alt_m"),
        )
    except ValueError as err:
        raise MissionFileError(None, "home", str(err)) from None


def _json_ned(wp: Any, i: int, home: GeoPoint) -> tuple[float, float, float]:
    where = f"waypoints[{i}]"
    if not isinstance(wp, dict):
        raise MissionFileError(None, where, "must be an object")
    if "north_m" in wp:
        n, e, d = (_number(wp.get(k), f"{where}.{k}") for k in ("north_m", "east_m", "down_m"))
        return n, e, d
    lat, lon, alt = (_number(wp.get(k), f"{where}.{k}") for k in ("lat_deg", "lon_deg", "alt_m"))
    if abs(lat) > 90.0 or abs(lon) > 180.0:
        raise MissionFileError(None, where, f"latitude {lat} / longitude {lon} out of range")
    ned = geodetic_to_flight_ned(lat, lon, home.alt_m + alt, home=home)
    return float(ned[0, 0]), float(ned[0, 1]), float(ned[0, 2])


def _field(wp: dict[str, Any], key: str, i: int, default: Any) -> Any:
    value = wp.get(key, default)
    return None if value is None else _number(value, f"waypoints[{i}].{key}")


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise MissionFileError(None, where, f"{value!r} is not a finite number")
    return float(value)

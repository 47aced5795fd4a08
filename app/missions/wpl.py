"""ArduPilot / Mission Planner "QGC WPL 110" waypoint files (``.waypoints``, ``.txt``).

Format (ArduPilot "Mission Planner file format"): a header line ``QGC WPL 110``, then one row
per item with 12 whitespace-separated fields::

    seq current frame command param1 param2 param3 param4 x(lat) y(lon) z(alt) autocontinue

Row 0 is the home position (a NAV_WAYPOINT, altitude AMSL). Items without a position carry
0, 0 as latitude and longitude. Fields are split on any whitespace (some files mix tabs and
spaces) and CRLF line ends are accepted.
"""

from __future__ import annotations

import math

from app.missions.geodesy import GeoPoint
from app.missions.mission_plan import (
    DEFAULT_MAX_ITEMS,
    Cmd,
    MissionFileError,
    MissionItem,
    MissionPlan,
    alt_frame_of,
    check_lat_lon,
)

__all__ = ["WPL_HEADER", "read_wpl", "write_wpl"]

WPL_HEADER = "QGC WPL 110"
_N_FIELDS = 12


def read_wpl(
    text: str, *, home: GeoPoint | None = None, max_items: int = DEFAULT_MAX_ITEMS
) -> MissionPlan:
    """Read a QGC WPL 110 file.

    Parameters
    ----------
    text : str
        The file's content.
    home : GeoPoint, optional
        Home position for files without a home row (row 0 not a NAV_WAYPOINT); it replaces the
        file's home row when given.
    max_items : int
        Refuse files with more rows than this.

    Raises
    ------
    MissionFileError
        Wrong header, truncated or non-numeric row, NaN or out-of-range position, unsupported
        frame, too many rows, no items, or no home.
    """
    lines = text.splitlines()
    if not lines or not text.strip():
        raise MissionFileError(None, "file", "is empty")
    header = lines[0].strip().lstrip("\ufeff")
    if header != WPL_HEADER:
        raise MissionFileError(1, "header", f"expected {WPL_HEADER!r}, found {header[:40]!r}")
    rows = [(i + 1, line.split()) for i, line in enumerate(lines) if i > 0 and line.strip()]
    if len(rows) > max_items + 1:
        raise MissionFileError(
            None, "items", f"{len(rows)} rows, more than the limit of {max_items} items"
        )
    items = [_parse_row(number, fields) for number, fields in rows]
    if not items:
        raise MissionFileError(None, "items", "the file has a header but no mission items")
    warnings: list[str] = []
    file_home, items = _split_home(items, home)
    if not items:
        raise MissionFileError(None, "items", "the file has a home position but no mission items")
    _check_sequence(items, warnings)
    return MissionPlan(home=file_home, items=items, warnings=warnings, source_format="wpl")


def write_wpl(plan: MissionPlan) -> str:
    """Write a plan as a QGC WPL 110 file (home row, then the items numbered from 1)."""
    h = plan.home
    rows = [
        WPL_HEADER,
        _row(0, 1, 0, Cmd.NAV_WAYPOINT, (0, 0, 0, 0), h.lat_deg, h.lon_deg, h.alt_m),
    ]
    for seq, item in enumerate(plan.items, start=1):
        lat = item.lat_deg if item.lat_deg is not None else 0.0
        lon = item.lon_deg if item.lon_deg is not None else 0.0
        alt = item.alt_m if item.alt_m is not None else 0.0
        rows.append(_row(seq, 0, item.frame, item.command, item.params, lat, lon, alt))
    return "\n".join(rows) + "\n"


def _row(
    seq: int,
    current: int,
    frame: int,
    command: int,
    params: tuple[float, float, float, float],
    lat: float,
    lon: float,
    alt: float,
) -> str:
    p = "\t".join(f"{v:.8f}" for v in params)
    return f"{seq}\t{current}\t{frame}\t{command}\t{p}\t{lat:.8f}\t{lon:.8f}\t{alt:.6f}\t1"


def _parse_row(line: int, fields: list[str]) -> MissionItem:
    if len(fields) != _N_FIELDS:
        what = "truncated" if len(fields) < _N_FIELDS else "too long"
        raise MissionFileError(
            line, "row", f"{what}: {len(fields)} fields, a WPL row has {_N_FIELDS}"
        )
    try:
        seq, _current, frame, command = (int(float(v)) for v in fields[:4])
        values = [float(v) for v in fields[4:11]]
    except ValueError as err:
        raise MissionFileError(line, "row", f"a field is not a number ({err})") from None
    lat, lon, alt = values[4:7]
    check_lat_lon(lat, lon, line=line, where="x/y (latitude/longitude)")
    if not math.isfinite(alt):
        raise MissionFileError(line, "z (altitude)", f"is not a number ({alt})")
    alt_frame = alt_frame_of(frame, command)
    if alt_frame is None:
        raise MissionFileError(
            line, "frame", f"MAV_FRAME {frame} is not supported (use 0, 3, 5, 6, 10 or 11)"
        )
    no_position = lat == 0.0 and lon == 0.0
    p1, p2, p3, p4 = values[:4]
    return MissionItem(
        command=command,
        frame=frame,
        params=(p1, p2, p3, p4),
        lat_deg=None if no_position else lat,
        lon_deg=None if no_position else lon,
        alt_m=alt,
        alt_frame=alt_frame,
        source=f"line {line}",
        source_line=line,
        source_index=seq,
    )


def _split_home(
    items: list[MissionItem], home: GeoPoint | None
) -> tuple[GeoPoint, list[MissionItem]]:
    first = items[0]
    is_home_row = first.source_index == 0 and first.command == Cmd.NAV_WAYPOINT
    if is_home_row:
        if home is not None:
            return home, items[1:]
        if not first.has_position:
            raise MissionFileError(first.source_line, "home", "the home row has no position")
        assert first.lat_deg is not None and first.lon_deg is not None
        alt = first.alt_m if first.alt_m is not None else 0.0
        return GeoPoint(first.lat_deg, first.lon_deg, alt), items[1:]
    if home is None:
        raise MissionFileError(
            first.source_line,
            "home",
            f"row {first.source_index} is {first.name}, not the home position: "
            "pass the home position (GeoPoint) to read this file",
        )
    return home, items


def _check_sequence(items: list[MissionItem], warnings: list[str]) -> None:
    seqs = [it.source_index for it in items]
    expected = list(range(seqs[0], seqs[0] + len(seqs)))
    if seqs != expected:
        missing = sorted(set(range(min(seqs), max(seqs) + 1)) - set(seqs))
        warnings.append(
            f"sequence numbers are not consecutive (missing {missing}); items are taken "
            "in file order"
        )

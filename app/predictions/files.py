"""Mission files: bytes of an uploaded or local file -> a mission request.

For now a JSON file of NED waypoints is read: either a list ``[[n, e, d], ...]`` or an object
with the fields of :class:`app.predictions.schemas.NedMissionIn` (``waypoints_ned_m`` ...).

PLUG-IN POINT for mission file formats (.plan, .waypoints/.txt QGC WPL, .mission): when
``app.missions`` is ready, :func:`read_mission_file` dispatches on the file's suffix to its
``MissionPlan`` readers and ``to_mission_spec`` (then ``mission_payload``), keeping the size
limit and mapping its errors to field paths under ``file``.
"""

from __future__ import annotations

import json
from pathlib import PurePath
from typing import Any

from pydantic import ValidationError

from app.errors import FieldError, InvalidInputError, PayloadTooLargeError
from app.predictions.schemas import NedMissionIn

__all__ = ["SUPPORTED_SUFFIXES", "read_mission_file"]

SUPPORTED_SUFFIXES = (".json",)


def read_mission_file(filename: str, data: bytes, *, max_bytes: int) -> NedMissionIn:
    """Parse a mission file; errors are 422 with paths under ``file`` (413 when too large)."""
    if len(data) > max_bytes:
        raise PayloadTooLargeError(f"The file has {len(data)} bytes; at most {max_bytes}.")
    suffix = PurePath(filename or "mission.json").suffix.lower() or ".json"
    if suffix not in SUPPORTED_SUFFIXES:
        raise InvalidInputError.at(
            ["file"],
            f"unsupported file type {suffix!r}; supported: {', '.join(SUPPORTED_SUFFIXES)}",
            "unsupported_format",
        )
    try:
        doc: Any = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InvalidInputError.at(["file"], f"not valid JSON: {exc}", "json_invalid") from exc
    if isinstance(doc, list):
        doc = {"waypoints_ned_m": doc}
    if isinstance(doc, dict):
        doc.setdefault("name", PurePath(filename or "mission").stem)
        doc.pop("type", None)
    try:
        return NedMissionIn.model_validate(doc)
    except ValidationError as exc:
        errors = []
        for err in exc.errors():
            loc: list[str | int] = ["file", *(p if isinstance(p, int) else str(p)
                                              for p in err["loc"])]  # fmt: skip
            field = ".".join(str(p) for p in loc)
            errors.append(FieldError(field=field, loc=loc, message=err["msg"], type=err["type"]))
        raise InvalidInputError(errors) from exc

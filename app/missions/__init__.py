"""Mission files and survey areas to the engine's waypoint list, and back.

Readers (:func:`read_mission_file`, :func:`read_mission_text`, :func:`read_wpl`,
:func:`read_plan`) give a :class:`MissionPlan`; :func:`convert_plan` / :func:`to_mission_spec`
turn it into an :class:`engine.mission.MissionSpec`; :func:`plan_from_waypoints_ned` builds a plan
from NED waypoints (e.g. an :mod:`engine.survey` pattern) for :func:`write_wpl`,
:func:`write_plan` or :func:`write_waypoints_json`.
"""

from app.missions.convert import (
    ConvertedMission,
    convert_plan,
    plan_from_waypoints_ned,
    to_mission_spec,
)
from app.missions.formats import (
    read_mission_file,
    read_mission_text,
    write_waypoints_json,
)
from app.missions.geodesy import GeoPoint
from app.missions.mission_plan import (
    DEFAULT_MAX_ITEMS,
    AltFrame,
    Cmd,
    MissionFileError,
    MissionItem,
    MissionPlan,
)
from app.missions.plan import read_plan, write_plan
from app.missions.wpl import read_wpl, write_wpl

__all__ = [
    "DEFAULT_MAX_ITEMS",
    "AltFrame",
    "Cmd",
    "ConvertedMission",
    "GeoPoint",
    "MissionFileError",
    "MissionItem",
    "MissionPlan",
    "convert_plan",
    "plan_from_waypoints_ned",
    "read_mission_file",
    "read_mission_text",
    "read_plan",
    "read_wpl",
    "to_mission_spec",
    "write_plan",
    "write_waypoints_json",
    "write_wpl",
]

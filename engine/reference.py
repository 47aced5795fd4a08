"""The paper's published flights, reconstructed as reference missions (REFERENCE.md §10).

The waypoints were not published; these reconstructions match the published geometry:

* ``long-survey`` ("case 2"): creeping line then parallel track over a rectangle 255 m
  east-west by 175 m north-south at 30 m, 5 m/s, 9 north-south legs spaced 31.9 m and 13
  east-west legs spaced 14.6 m (22 legs, 20 turns inside the patterns, 43 waypoints; made by
  ``engine.survey.paper_long_survey_waypoints``), home at the south-west corner,
  mean wind 7 m/s from 225° with Dryden turbulence (the paper's seeds). Measured in flight:
  1271.55 s and 537.063 kJ.
* ``short-triangle`` ("case 1"): a triangle of 10 waypoints (take-off and landing included),
  highest point 30 m, waypoint radius 2 m, wind 4.5 m/s from 220°.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from engine.api import WindSpec
from engine.mission import MissionSpec
from engine.survey import paper_long_survey_waypoints

__all__ = ["LONG_SURVEY", "REFERENCE_MISSIONS", "SHORT_TRIANGLE", "ReferenceMission"]

#: Energy (J) and flight time (s) measured in the paper's long flight.
LONG_SURVEY_MEASURED_ENERGY_J = 537_063.0
LONG_SURVEY_MEASURED_TIME_S = 1271.55


@dataclass(frozen=True)
class ReferenceMission:
    """A mission with the wind it was flown in."""

    name: str
    mission: MissionSpec
    wind: WindSpec
    description: str


LONG_SURVEY = ReferenceMission(
    name="long-survey",
    mission=MissionSpec(paper_long_survey_waypoints(), cruise_speed_m_s=5.0, name="long-survey"),
    wind=WindSpec(speed_m_s=7.0, from_azimuth_rad=math.radians(225.0), turbulence=True),
    description="Paper case 2: creeping line + parallel track survey, 30 m, 5 m/s, 7 m/s wind",
)

_TRIANGLE = np.array([
    [0.0, 0.0, -10.0],
    [20.0, 0.0, -15.0],
    [40.0, 0.0, -20.0],
    [30.0, 20.0, -25.0],
    [20.0, 40.0, -30.0],
    [10.0, 20.0, -25.0],
    [0.0, 0.0, -20.0],
    [0.0, 0.0, -10.0],
])  # fmt: skip

SHORT_TRIANGLE = ReferenceMission(
    name="short-triangle",
    mission=MissionSpec(_TRIANGLE, cruise_speed_m_s=3.0, name="short-triangle"),
    wind=WindSpec(speed_m_s=4.5, from_azimuth_rad=math.radians(220.0), turbulence=True),
    description="Paper case 1: triangle of 10 waypoints up to 30 m, 4.5 m/s wind (reconstructed)",
)

REFERENCE_MISSIONS = {m.name: m for m in (LONG_SURVEY, SHORT_TRIANGLE)}

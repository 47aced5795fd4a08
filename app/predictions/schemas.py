"""Prediction request models: the mission, wind, vehicle, initial charge and options.

Waypoints are NED metres at the home point with z *down* (30 m up is ``-30``), or latitude and
longitude with altitude above home; a survey is a region and a pattern (``engine.survey``);
the engine's reference missions are addressable by name.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    ValidationError,
    ValidatorFunctionWrapHandler,
    field_validator,
    model_validator,
)

from app.montecarlo.schemas import MonteCarloIn

__all__ = [
    "CameraIn",
    "GeoPointIn",
    "GeodeticMissionIn",
    "HomeIn",
    "LatLonIn",
    "MissionFileOptionsIn",
    "MissionIn",
    "NedMissionIn",
    "OptionsIn",
    "PredictionCreate",
    "ReferenceMissionIn",
    "SurveyMissionIn",
    "SurveyPattern",
    "VehicleRef",
    "WindIn",
]

_MAX_WP = 10_000
#: Largest NED coordinate (m): 10 000 km, far beyond any multirotor route (an estimate chosen
#: to keep every derived length finite; the engine refuses what it cannot fly anyway).
_MAX_NED_M = 1e7
NedM = Annotated[float, Field(ge=-_MAX_NED_M, le=_MAX_NED_M)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class _RouteOptions(_Strict):
    cruise_speed_m_s: float = Field(default=5.0, gt=0.0, le=30.0)
    waypoint_radius_m: float = Field(default=2.0, gt=0.0, le=100.0)
    lookahead_m: float = Field(default=8.0, gt=0.0, le=500.0)
    takeoff: bool = Field(
        default=True, description="Climb vertically from home to the first waypoint."
    )
    return_to_start: bool = Field(
        default=True, description="Fly back above home after the last one."
    )
    land: bool = Field(default=True, description="Descend vertically to the ground at the end.")
    name: str = Field(default="mission", max_length=200)


class NedMissionIn(_RouteOptions):
    """Waypoints in a local north-east-down frame at home (m)."""

    type: Literal["ned"] = "ned"
    waypoints_ned_m: list[tuple[NedM, NedM, NedM]] = Field(min_length=1, max_length=_MAX_WP)
    speeds_m_s: list[Annotated[float, Field(gt=0.0, le=100.0)] | None] | None = Field(
        default=None, max_length=_MAX_WP, description="Speed of the leg ending at each waypoint."
    )
    hold_s: list[Annotated[float, Field(ge=0.0, le=86_400.0)]] | None = Field(
        default=None, max_length=_MAX_WP)
    source_indices: list[Annotated[int, Field(ge=0, le=2**31 - 1)]] | None = Field(
        default=None, max_length=_MAX_WP,
        description="Item of the mission file each waypoint came from (set by file uploads).",
    )
    spline: list[bool] | None = Field(
        default=None, max_length=_MAX_WP,
        description="True where the leg ending at the waypoint is a spline "
                    "(NAV_SPLINE_WAYPOINT; flown on a spline by the 'arducopter' navigation "
                    "model, straight by the others).",
    )  # fmt: skip


class GeoPointIn(_Strict):
    """A point by latitude, longitude (deg) and altitude above home (m)."""

    lat_deg: float = Field(ge=-90.0, le=90.0)
    lon_deg: float = Field(ge=-180.0, le=180.0)
    alt_m: float = Field(default=0.0, ge=-500.0, le=10_000.0)
    hold_s: float = Field(default=0.0, ge=0.0, le=86_400.0)
    speed_m_s: float | None = Field(default=None, gt=0.0, le=30.0)


class GeodeticMissionIn(_RouteOptions):
    """Waypoints by latitude and longitude, altitudes above home."""

    type: Literal["geodetic"] = "geodetic"
    home: GeoPointIn
    waypoints: list[GeoPointIn] = Field(min_length=1, max_length=_MAX_WP)


class LatLonIn(_Strict):
    """A point by latitude and longitude (deg)."""

    lat_deg: float = Field(ge=-90.0, le=90.0)
    lon_deg: float = Field(ge=-180.0, le=180.0)


class HomeIn(LatLonIn):
    """The home point: latitude, longitude (deg) and altitude above mean sea level (m)."""

    alt_m: float = Field(default=0.0, ge=-500.0, le=9000.0)


class CameraIn(_Strict):
    """A nadir camera that sets the track spacing: footprint width times (1 - overlap)."""

    sensor_width_mm: float = Field(gt=0.0, le=100.0, description="Sensor width across track")
    focal_length_mm: float = Field(gt=0.0, le=1000.0)
    side_overlap: float = Field(default=0.7, ge=0.0, lt=1.0)


SurveyPattern = Literal["creeping_line", "parallel_track", "expanding_square", "sector_search"]


def _paper_patterns() -> list[SurveyPattern]:
    return ["creeping_line", "parallel_track"]


class SurveyMissionIn(_RouteOptions):
    """A survey of a convex region (paper §2.5), flown as one or more search patterns.

    Creeping line: legs across the region's longest side; parallel track: legs along it (each
    pattern after the first starts at the corner nearest the end of the one before, so the
    paper's ``["creeping_line", "parallel_track"]`` scans the area twice). Expanding square and
    sector search start at ``datum_ned_m`` (default: the region's centroid).
    """

    type: Literal["survey"] = "survey"
    region_ned_m: list[tuple[NedM, NedM]] | None = Field(
        default=None, min_length=4, max_length=100,
        description="Vertices (north_m, east_m) at home, convex, in order.",
    )  # fmt: skip
    region: list[LatLonIn] | None = Field(
        default=None, min_length=4, max_length=100, description="Vertices by latitude/longitude."
    )
    home: HomeIn | None = Field(default=None, description="Home point; needed with 'region'.")
    alt_m: float = Field(gt=0.0, le=500.0, description="Survey altitude above home.")
    spacing_m: float | None = Field(default=None, gt=0.0, le=10_000.0,
                                    description="Track spacing; or give 'camera'.")  # fmt: skip
    camera: CameraIn | None = None
    patterns: list[SurveyPattern] = Field(
        default_factory=_paper_patterns, min_length=1, max_length=8
    )
    edge_inset_m: float | None = Field(
        default=None, ge=0.0, le=10_000.0,
        description="Outer legs inside the edges; default spacing / 2.",
    )  # fmt: skip
    datum_ned_m: tuple[NedM, NedM] | None = Field(
        default=None, description="Start of expanding square / sector search (north_m, east_m)."
    )
    radius_m: float | None = Field(
        default=None, gt=0.0, le=10_000.0,
        description="Sector search leg length; default the datum's distance to the nearest edge.",
    )  # fmt: skip
    n_sectors: int = Field(default=3, ge=3, le=31, description="Sector search: odd number.")
    n_legs: int | None = Field(
        default=None, ge=1, le=10_000, description="Expanding square legs; default: fill."
    )
    first_bearing_deg: float = Field(default=0.0, ge=-360.0, le=360.0)
    heading_deg: float | None = Field(
        default=None, ge=0.0, lt=180.0,
        description="Leg bearing (deg from north, mod 180) of the first creeping_line or "
        "parallel_track pattern; later ones keep their angle to it. Default: creeping line "
        "across the region's longest side, parallel track along it. A survey_heading_deg "
        "sweep finds the heading of least energy.",
    )  # fmt: skip


class MissionFileOptionsIn(_Strict):
    """How to fly an uploaded mission file (.plan, .waypoints/.txt, plain JSON)."""

    cruise_speed_m_s: float | None = Field(
        default=None, gt=0.0, le=30.0,
        description="Speed before any DO_CHANGE_SPEED; default the plan's hoverSpeed, else 5.",
    )  # fmt: skip
    terrain_amsl_m: float | None = Field(
        default=None, ge=-500.0, le=9000.0,
        description="Height of the (flat) terrain AMSL, for terrain-frame altitudes.",
    )  # fmt: skip
    home: HomeIn | None = Field(default=None, description="Home for files without a home row.")
    return_to_start: bool = Field(default=True, description="For files without RTL or LAND.")
    land: bool = Field(default=True, description="For files without RTL or LAND.")
    waypoint_radius_m: float = Field(default=2.0, gt=0.0, le=100.0)
    lookahead_m: float = Field(default=8.0, gt=0.0, le=500.0)
    name: str | None = Field(default=None, max_length=200, description="Default: file name.")


class ReferenceMissionIn(_Strict):
    """One of the engine's reference missions (``GET /v1/reference-missions``)."""

    type: Literal["reference"] = "reference"
    name: str = Field(examples=["long-survey", "short-triangle"])


# Mission files (.plan, .waypoints, ...) are read by app.missions; they arrive through
# POST /v1/predictions/upload (app.predictions.files), not through this union.
def _mission_type(value: Any) -> str:
    """The union's tag: ``type``, ``"ned"`` when absent (the NED model's default)."""
    if isinstance(value, dict):
        return str(value.get("type", "ned"))
    return str(getattr(value, "type", "ned"))


#: Mission kinds by their ``type``; error paths omit the tag (``body.mission.<field>``).
MISSION_TYPES = ("ned", "geodetic", "survey", "reference")
MissionIn = Annotated[
    Annotated[NedMissionIn, Tag("ned")] | Annotated[GeodeticMissionIn, Tag("geodetic")]
    | Annotated[SurveyMissionIn, Tag("survey")] | Annotated[ReferenceMissionIn, Tag("reference")],
    Discriminator(_mission_type, custom_error_type="mission_type_invalid",
                  custom_error_message="'type' must be one of 'ned', 'geodetic', 'survey', "
                                       "'reference'"),
]  # fmt: skip


class WindIn(_Strict):
    """Mean wind and Dryden turbulence."""

    speed_m_s: float = Field(default=0.0, ge=0.0, le=40.0)
    from_deg: float = Field(default=0.0, ge=-360.0, le=360.0, description="Azimuth it blows from.")
    turbulence: bool = False
    seed: int | None = Field(default=None, ge=0, le=2**32 - 3,
        description="Seed of the u stream (v, w: seed+1, seed+2); default the paper's 23341.",
    )  # fmt: skip


class VehicleRef(_Strict):
    """A vehicle by profile id, or inline engine parameters (missing ones: M690A values)."""

    id: str | None = Field(default=None, max_length=64, examples=["m690a"])
    params: dict[str, Any] | None = None

    @model_validator(mode="after")
    def _one_of(self) -> VehicleRef:
        if (self.id is None) == (self.params is None):
            raise ValueError("give exactly one of 'id' and 'params'")
        return self


class OptionsIn(_Strict):
    """Numerical options."""

    dt_s: float = Field(
        default=0.001, ge=1e-4, le=0.05, description="RK4 step; 0.01 is the fast mode."
    )
    output_rate_hz: float = Field(default=10.0, gt=0.0, le=1000.0)
    controller_rate_hz: Annotated[float, Field(ge=10.0, le=10_000.0)] | Literal["every_step"] = (
        Field(
            default=500.0,
            description="Rate of the autopilot and guidance (Hz), rounded to whole steps; "
            "500 (the engine's default) or \"every_step\" to run them at every RK4 step",
            examples=[500.0, "every_step"],
        )
    )
    max_flight_time_s: float | None = Field(default=None, ge=1.0, le=86_400.0)

    @field_validator("controller_rate_hz", mode="wrap")
    @classmethod
    def _rate_or_every_step(cls, value: Any, handler: ValidatorFunctionWrapHandler) -> Any:
        # One error naming the field, rather than one per member of the union.
        try:
            return handler(value)
        except ValidationError:
            raise ValueError('a rate from 10 to 10000 Hz, or "every_step"') from None


class ReserveIn(_Strict):
    """The reserve to land with (issue 11): a state of charge, or an energy if given."""

    soc_pct: float = Field(default=20.0, ge=0.0, le=100.0,
                           description="Reserve state of charge at landing (%)")  # fmt: skip
    wh: float | None = Field(default=None, ge=0.0, le=1e6,
                             description="Reserve energy (W h); replaces soc_pct")  # fmt: skip
    max_current_a: float | None = Field(
        default=None, gt=0.0, le=1e5, description="Rated continuous pack current (A)"
    )


class PredictionCreate(_Strict):
    """A prediction request."""

    mission: MissionIn
    wind: WindIn | None = Field(
        default=None, description="Default: calm, or a reference's own wind."
    )
    vehicle: VehicleRef = Field(default_factory=lambda: VehicleRef(id="m690a"))
    initial_soc_pct: float = Field(default=100.0, ge=1.0, le=100.0)
    options: OptionsIn = Field(default_factory=OptionsIn)
    label: str | None = Field(default=None, max_length=200)
    reserve: ReserveIn = Field(default_factory=ReserveIn,
                               description="Reserve of the go / no-go verdict")  # fmt: skip
    point_of_no_return: bool = Field(
        default=False, description="Also find the point of no return (return flights from "
        "snapshots along the route, flown with the model: about 32 more flights)",
    )
    monte_carlo: MonteCarloIn | None = Field(
        default=None, description="Fly many disturbed runs (results: /v1/jobs/{id}/monte-carlo)."
    )

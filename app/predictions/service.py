"""Predictions: request -> validated engine inputs -> a queued job."""

from __future__ import annotations

import math
import uuid
from dataclasses import replace
from typing import Any

import numpy as np
import pymap3d
from sqlalchemy import func, select
from sqlalchemy.orm import Session

from app.auth.quota import check_quota
from app.db import utcnow
from app.errors import InvalidInputError, QueueFullError, VehicleNotFoundError
from app.jobs.models import Job
from app.jobs.payload import Prepared, inputs_payload
from app.jobs.registry import JobKind
from app.jobs.schemas import JobStatus
from app.missions.convert import spline_warnings
from app.predictions.schemas import (
    GeodeticMissionIn,
    NedMissionIn,
    PredictionCreate,
    ReferenceMissionIn,
    SurveyMissionIn,
)
from app.predictions.survey import survey_waypoints
from app.settings import Settings
from app.vehicles.service import params_from_json, resolve_vehicle
from engine import (
    REFERENCE_MISSIONS,
    InvalidParameterError,
    MissionSpec,
    SimOptions,
    VehicleParams,
    WindSpec,
    flight_route,
    nominal_duration_s,
)

__all__ = ["Prepared", "prepare", "submit"]

#: Engine field names -> request field paths, where they differ.
_RENAMES = {
    "wind.from_azimuth_rad": "wind.from_deg",
    "wind.seeds": "wind.seed",
    "options.initial_soc": "initial_soc_pct",
}


def _engine_error(exc: InvalidParameterError, prefix: list[str | int]) -> InvalidInputError:
    renamed = InvalidParameterError(_RENAMES.get(exc.field, exc.field), exc.reason)
    return InvalidInputError.from_engine(renamed, prefix)


def _mission(m: Any) -> tuple[MissionSpec, WindSpec | None]:
    common = {} if isinstance(m, ReferenceMissionIn) else m.model_dump(
        include={"cruise_speed_m_s", "waypoint_radius_m", "lookahead_m", "takeoff",
                 "return_to_start", "land", "name"})  # fmt: skip
    if isinstance(m, ReferenceMissionIn):
        ref = REFERENCE_MISSIONS.get(m.name)
        if ref is None:
            known = ", ".join(sorted(REFERENCE_MISSIONS))
            raise InvalidInputError.at(["body", "mission", "name"], f"unknown; one of {known}")
        return ref.mission, ref.wind
    if isinstance(m, NedMissionIn):
        speeds = None if m.speeds_m_s is None else np.array(m.speeds_m_s, dtype=np.float64)
        hold = None if m.hold_s is None else np.array(m.hold_s, dtype=np.float64)
        src = None if m.source_indices is None else np.array(m.source_indices, dtype=np.int64)
        spl = None if m.spline is None else np.array(m.spline, dtype=bool)
        return MissionSpec(np.array(m.waypoints_ned_m, dtype=np.float64), speeds_m_s=speeds,
                           hold_s=hold, source_indices=src, spline=spl, **common), None  # fmt: skip
    if isinstance(m, SurveyMissionIn):
        return MissionSpec(survey_waypoints(m), **common), None
    assert isinstance(m, GeodeticMissionIn)
    h = m.home
    lat = np.array([w.lat_deg for w in m.waypoints])
    lon = np.array([w.lon_deg for w in m.waypoints])
    n, e, _ = pymap3d.geodetic2ned(lat, lon, np.full(lat.shape, h.alt_m), h.lat_deg, h.lon_deg,
                                   h.alt_m)  # fmt: skip
    # Altitudes are above home, as autopilots fly them (no Earth-curvature drop of "down").
    d = -np.array([w.alt_m for w in m.waypoints])
    speeds = np.array([np.nan if w.speed_m_s is None else w.speed_m_s for w in m.waypoints])
    wps = np.column_stack([np.atleast_1d(n), np.atleast_1d(e), d])
    return MissionSpec(wps, speeds_m_s=speeds, hold_s=np.array([w.hold_s for w in m.waypoints]),
                       **common), None  # fmt: skip


def _vehicle(session: Session | None, body: PredictionCreate) -> VehicleParams:
    ref = body.vehicle
    if ref.params is not None:
        return params_from_json(ref.params, ["body", "vehicle", "params"])
    assert ref.id is not None
    if session is None:
        from app.vehicles.service import PRESET_IDS

        preset = PRESET_IDS.get(ref.id.lower())
        if preset is None:
            raise InvalidInputError.at(["body", "vehicle", "id"], "not a preset (no database)")
        return preset
    try:
        return resolve_vehicle(session=session, vehicle_id=ref.id)
    except VehicleNotFoundError as exc:
        raise InvalidInputError.at(["body", "vehicle", "id"], exc.detail, "not_found") from exc


def prepare(*, session: Session | None, settings: Settings, body: PredictionCreate) -> Prepared:
    """Validate ``body`` against the engine and the service's bounds; build the payload.

    ``session`` may be None (the command line's local mode): then only presets resolve.
    """
    try:
        spec, ref_wind = _mission(body.mission)
    except InvalidParameterError as exc:
        raise _engine_error(exc, ["body", "mission"]) from exc
    n_wp = spec.waypoints_ned_m.shape[0]
    if n_wp > settings.max_waypoints:
        loc: list[str | int] = ["body", "mission"]
        raise InvalidInputError.at(loc, f"{n_wp} waypoints; at most {settings.max_waypoints}")
    vehicle = _vehicle(session, body)
    w, o = body.wind, body.options
    try:
        if w is not None:
            seed = 23341 if w.seed is None else w.seed
            wind = WindSpec(speed_m_s=w.speed_m_s, from_azimuth_rad=math.radians(w.from_deg),
                            turbulence=w.turbulence, seeds=(seed, seed + 1, seed + 2))  # fmt: skip
        else:
            wind = ref_wind or WindSpec()
        ctrl_hz = None if o.controller_rate_hz == "every_step" else o.controller_rate_hz
        options = SimOptions(dt_s=o.dt_s, controller_rate_hz=ctrl_hz,
                             output_rate_hz=o.output_rate_hz,
                             initial_soc=body.initial_soc_pct / 100.0,
                             max_flight_time_s=o.max_flight_time_s)  # fmt: skip
    except InvalidParameterError as exc:
        raise _engine_error(exc, ["body"]) from exc
    if o.output_rate_hz > settings.max_output_rate_hz:
        raise InvalidInputError.at(["body", "options", "output_rate_hz"],
                                   f"at most {settings.max_output_rate_hz:g} Hz")  # fmt: skip
    _check_distance(spec, body, settings)
    nominal_s = nominal_duration_s(flight_route(spec, vehicle), vehicle)
    if o.max_flight_time_s is not None and o.max_flight_time_s > settings.max_flight_time_s:
        raise InvalidInputError.at(["body", "options", "max_flight_time_s"],
                                   f"at most {settings.max_flight_time_s:.0f} s")  # fmt: skip
    # A mission longer than the battery is flown until the battery ends it, or until the
    # flight-time cap does (outcome time_limit): never refused for its length (issue 11).
    limit_s = min(o.max_flight_time_s or 2.0 * nominal_s + 120.0, settings.max_flight_time_s)
    rows = limit_s * o.output_rate_hz
    if rows > settings.max_series_rows:
        raise InvalidInputError.at(["body", "options", "output_rate_hz"],
                                   f"up to {rows:.0f} output samples; at most "
                                   f"{settings.max_series_rows}")  # fmt: skip
    payload = {
        **inputs_payload(spec, vehicle, wind, replace(options, max_flight_time_s=limit_s)),
        "reserve": body.reserve.model_dump(),
        "point_of_no_return": body.point_of_no_return,
        "home": _home(body.mission),
        # What the API's progress divides the simulated time by (app.jobs.service).
        "nominal_duration_s": nominal_s,
    }
    prepared = Prepared(payload, math.ceil(nominal_s / o.dt_s), body.vehicle.id)
    if body.monte_carlo is not None:  # issue 6: many disturbed runs of this prediction
        from app.montecarlo.service import with_monte_carlo

        return with_monte_carlo(prepared, body=body, settings=settings)
    return prepared


def _home(m: Any) -> dict[str, float] | None:
    """The geodetic home, for the lat/lon of the verdict's limit crossings."""
    if isinstance(m, GeodeticMissionIn):
        return {"lat_deg": m.home.lat_deg, "lon_deg": m.home.lon_deg, "alt_m": m.home.alt_m}
    return None


def _check_distance(spec: MissionSpec, body: PredictionCreate, settings: Settings) -> None:
    """Refuse waypoints farther from home than a multirotor can be (a wrong home, mostly)."""
    m = body.mission
    if isinstance(m, GeodeticMissionIn):  # great-circle (haversine, mean Earth radius)
        lat0, lon0 = math.radians(m.home.lat_deg), math.radians(m.home.lon_deg)
        lat = np.radians([w.lat_deg for w in m.waypoints])
        lon = np.radians([w.lon_deg for w in m.waypoints])
        h = (np.sin((lat - lat0) / 2.0) ** 2
             + math.cos(lat0) * np.cos(lat) * np.sin((lon - lon0) / 2.0) ** 2)  # fmt: skip
        dist = 2.0 * 6_371_008.8 * np.arcsin(np.sqrt(np.clip(h, 0.0, 1.0)))
    else:
        wps = spec.waypoints_ned_m
        dist = np.hypot(wps[:, 0], wps[:, 1])
    k = int(np.argmax(dist))
    if dist[k] > settings.max_home_distance_m:
        loc: list[str | int] = ["body", "mission"]
        if isinstance(body.mission, GeodeticMissionIn):
            loc.append("home")
        raise InvalidInputError.at(loc, f"waypoint {k} is {dist[k] / 1000.0:.0f} km from home; "
                                   f"at most {settings.max_home_distance_m / 1000.0:.0f} km "
                                   "(is the home right?)")  # fmt: skip


def submit(*, session: Session, settings: Settings, body: PredictionCreate,
           kind: str = JobKind.PREDICTION,
           source: dict[str, Any] | None = None) -> Job:  # fmt: skip
    """Validate and store a prediction job (``queued``); the caller commits, then wakes the
    dispatcher. ``source`` (an uploaded file's name, format and warnings) is stored with the
    request, under ``"file"``."""
    prepared = prepare(session=session, settings=settings, body=body)
    if source is not None and source.get("warnings"):  # a spline's warning names the model
        nav = prepared.payload["vehicle"]["autopilot"]["navigation"]
        source = {**source, "warnings": spline_warnings(source["warnings"], nav)}
    if body.monte_carlo is not None:
        kind = JobKind.MONTE_CARLO
    queued = session.scalar(select(func.count()).select_from(Job)
                            .where(Job.status == JobStatus.queued)) or 0  # fmt: skip
    if queued >= settings.max_queued_jobs:
        raise QueueFullError(f"{queued} jobs are waiting; retry later.",
                             headers={"Retry-After": "5"})  # fmt: skip
    check_quota(session, settings)
    job = Job(id=str(uuid.uuid4()), kind=JobKind(kind).value, status=JobStatus.queued,
              label=body.label, vehicle_id=prepared.vehicle_id, request=_request(body, source),
              payload=prepared.payload, attempts=0, expected_steps=prepared.expected_steps,
              created_at=utcnow())  # fmt: skip
    session.add(job)
    session.flush()
    return job


def _request(body: PredictionCreate, source: dict[str, Any] | None) -> dict[str, Any]:
    request = body.model_dump(mode="json")
    if source is not None:
        request["file"] = source
    return request

"""Flight-log ingestion: ArduPilot DataFlash and MAVLink telemetry logs to `FlightLog`.

``parse_log(path)`` is the entry point; `FlightLog.summary` gives a JSON-able digest.
"""

from app.flightlogs.flightlog import (
    ArmSession,
    AttitudeSeries,
    BatterySeries,
    CtunSeries,
    EkfSeries,
    EnergySummary,
    EscSeries,
    FlightLog,
    FlightLogError,
    GpsSeries,
    Home,
    LogMetadata,
    MissionItem,
    ModeChange,
    PositionSeries,
    RateSeries,
    RcouSeries,
    TimeGap,
    WindSeries,
)
from app.flightlogs.parser import parse_log
from app.flightlogs.summary import summarize

__all__ = [
    "ArmSession",
    "AttitudeSeries",
    "BatterySeries",
    "CtunSeries",
    "EkfSeries",
    "EnergySummary",
    "EscSeries",
    "FlightLog",
    "FlightLogError",
    "GpsSeries",
    "Home",
    "LogMetadata",
    "MissionItem",
    "ModeChange",
    "PositionSeries",
    "RateSeries",
    "RcouSeries",
    "TimeGap",
    "WindSeries",
    "parse_log",
    "summarize",
]

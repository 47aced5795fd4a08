"""Translate MAVLink telemetry (.tlog) tables into the DataFlash vocabulary (pure).

The builders then treat a tlog like a DataFlash log: SYS_STATUS/BATTERY_STATUS become
BAT, GPS_RAW_INT GPS, GLOBAL_POSITION_INT POS, LOCAL_POSITION_NED XKF1, WIND XKF2,
ATTITUDE ATT and RATE, VFR_HUD CTUN, HEARTBEAT ARM and MODE, MISSION_ITEM(_INT) CMD,
PARAM_VALUE PARM, STATUSTEXT MSG, ESC_TELEMETRY_1_TO_4 ESC, SERVO_OUTPUT_RAW RCOU.
Units are converted here to the DataFlash ones (V, A, deg, m, m/s).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from app.flightlogs.raw import FloatArray, RawLog, RawTable

Columns = dict[str, npt.NDArray[np.generic]]
_ARMED_FLAG = 128  # MAV_MODE_FLAG_SAFETY_ARMED
_AUTOPILOT_INVALID = 8  # MAV_AUTOPILOT_INVALID: GCS and other non-vehicles
_UINT16_UNKNOWN = 65535
_HJ_PER_WH = 36.0


def _nan_where(values: FloatArray, unknown: float) -> FloatArray:
    return np.where(values == unknown, np.nan, values)


def _held(src: RawTable, col: str, times: FloatArray, unknown: float = -1.0) -> FloatArray:
    """Last value of ``src[col]`` at each of ``times`` (NaN before the first)."""
    k = np.searchsorted(src.time_s, times, side="right") - 1
    vals = _nan_where(src.num(col), unknown)
    return np.where(k >= 0, vals[np.clip(k, 0, None)], np.nan)


def _bat(tabs: dict[str, RawTable]) -> Columns | None:
    sys = tabs.get("SYS_STATUS")
    if sys is None:
        return None
    cols: Columns = {
        "Volt": _nan_where(sys.num("voltage_battery"), _UINT16_UNKNOWN) / 1000.0,
        "Curr": _nan_where(sys.num("current_battery"), -1.0) / 100.0,
    }
    bs = tabs.get("BATTERY_STATUS")
    if bs is not None:
        cols["CurrTot"] = _held(bs, "current_consumed", sys.time_s)
        cols["EnrgTot"] = _held(bs, "energy_consumed", sys.time_s) / _HJ_PER_WH
    return cols


def _gps(t: RawTable) -> Columns:
    return {"Status": t.num("fix_type"), "Lat": t.num("lat") * 1e-7, "Lng": t.num("lon") * 1e-7,
            "Alt": t.num("alt") / 1000.0, "NSats": t.num("satellites_visible"),
            "Spd": t.num("vel") / 100.0}  # fmt: skip


def _pos(t: RawTable) -> Columns:
    return {"Lat": t.num("lat") * 1e-7, "Lng": t.num("lon") * 1e-7, "Alt": t.num("alt") / 1000.0}


def _ekf(t: RawTable) -> Columns:
    keys = {"VN": "vx", "VE": "vy", "VD": "vz", "PN": "x", "PE": "y", "PD": "z"}
    return {k: t.num(v) for k, v in keys.items()}


def _att(t: RawTable) -> Columns:
    return {k: np.rad2deg(t.num(v)) for k, v in (("Roll", "roll"), ("Pitch", "pitch"),
                                                  ("Yaw", "yaw"))}  # fmt: skip


def _rate(t: RawTable) -> Columns:
    return {k: np.rad2deg(t.num(v)) for k, v in (("R", "rollspeed"), ("P", "pitchspeed"),
                                                  ("Y", "yawspeed"))}  # fmt: skip


def _wind(t: RawTable) -> Columns:
    # WIND.direction is where the wind comes from; VWN/VWE are where the air goes.
    speed, direction = t.num("speed"), np.deg2rad(t.num("direction"))
    return {"VWN": -speed * np.cos(direction), "VWE": -speed * np.sin(direction)}


def _ctun(t: RawTable) -> Columns:
    nan = np.full(len(t), np.nan)
    return {"ThI": nan, "ThO": t.num("throttle") / 100.0, "Alt": t.num("alt"),
            "CRt": t.num("climb")}  # fmt: skip


def _cmd(t: RawTable) -> Columns:
    scale = 1e-7 if t.name == "MISSION_ITEM_INT" else 1.0
    cols: Columns = {"CNum": t.num("seq"), "CId": t.num("command"), "Alt": t.num("z"),
                     "Lat": t.num("x") * scale, "Lng": t.num("y") * scale,
                     "Frame": t.num("frame")}  # fmt: skip
    cols.update({f"Prm{k}": t.num(f"param{k}") for k in range(1, 5)})
    return cols


def _rcou(t: RawTable) -> Columns:
    return {f"C{k}": t.num(f"servo{k}_raw") for k in range(1, 9) if t.has(f"servo{k}_raw")}


_SIMPLE: dict[str, tuple[str, Callable[[RawTable], Columns]]] = {
    "GPS_RAW_INT": ("GPS", _gps),
    "GLOBAL_POSITION_INT": ("POS", _pos),
    "LOCAL_POSITION_NED": ("XKF1", _ekf),
    "ATTITUDE": ("ATT", _att),
    "WIND": ("XKF2", _wind),
    "VFR_HUD": ("CTUN", _ctun),
    "MISSION_ITEM_INT": ("CMD", _cmd),
    "MISSION_ITEM": ("CMD", _cmd),
    "SERVO_OUTPUT_RAW": ("RCOU", _rcou),
}


def _esc(t: RawTable) -> RawTable:
    rpm, volt, curr = (np.atleast_2d(t.num(c)) for c in ("rpm", "voltage", "current"))
    temp = np.atleast_2d(t.num("temperature"))
    n, motors = rpm.shape
    cols: Columns = {
        "Instance": np.tile(np.arange(motors, dtype=np.float64), n),
        "RPM": rpm.ravel(),
        "Volt": volt.ravel() / 100.0,
        "Curr": curr.ravel() / 100.0,
        "Temp": temp.ravel(),
    }
    return RawTable("ESC", np.repeat(t.time_s, motors), cols)


def _heartbeat_tables(hb: RawTable) -> dict[str, RawTable]:
    armed = (hb.num("base_mode").astype(np.int64) & _ARMED_FLAG) > 0
    # The first heartbeat is a change only when armed (logging started while armed).
    change = np.concatenate([armed[:1], armed[1:] != armed[:-1]])
    modes = hb.num("custom_mode")
    mode_change = np.concatenate([[True], modes[1:] != modes[:-1]])
    return {
        "ARM": RawTable("ARM", hb.time_s[change], {"ArmState": armed[change].astype(np.float64)}),
        "MODE": RawTable("MODE", hb.time_s[mode_change], {"ModeNum": modes[mode_change]}),
    }


def _vehicle_rows(raw: RawLog) -> dict[str, RawTable]:
    """Keep the messages of the vehicle (the system of the first autopilot heartbeat)."""
    hb = raw.tables.get("HEARTBEAT")
    if hb is None:
        return dict(raw.tables)
    vehicle = hb.num("autopilot") != _AUTOPILOT_INVALID
    if not np.any(vehicle):
        return {}
    system = np.floor(hb.num("_src")[vehicle][0] / 256.0)
    out = {n: t.select(np.floor(t.num("_src") / 256.0) == system) for n, t in raw.tables.items()}
    beats = out["HEARTBEAT"]
    out["HEARTBEAT"] = beats.select(beats.num("autopilot") != _AUTOPILOT_INVALID)
    return {n: t for n, t in out.items() if len(t)}


def tlog_to_dataflash(raw: RawLog, mode_names: dict[int, str]) -> RawLog:
    """Return ``raw`` with its MAVLink tables renamed and converted to DataFlash ones.

    Parameters
    ----------
    raw : RawLog
        Tables named after MAVLink messages, columns after their fields.
    mode_names : dict of int to str
        Flight mode number to name for the vehicle type.

    Returns
    -------
    RawLog
        The same log in the DataFlash vocabulary.
    """
    tabs = _vehicle_rows(raw)
    out: dict[str, RawTable] = {}
    for name, (df_name, convert) in _SIMPLE.items():
        if name in tabs and df_name not in out:
            out[df_name] = RawTable(df_name, tabs[name].time_s, convert(tabs[name]))
    if "ATTITUDE" in tabs:
        out["RATE"] = RawTable("RATE", tabs["ATTITUDE"].time_s, _rate(tabs["ATTITUDE"]))
    if (bat := _bat(tabs)) is not None:
        out["BAT"] = RawTable("BAT", tabs["SYS_STATUS"].time_s, bat)
    if "ESC_TELEMETRY_1_TO_4" in tabs:
        out["ESC"] = _esc(tabs["ESC_TELEMETRY_1_TO_4"])
    if "HEARTBEAT" in tabs:
        out.update(_heartbeat_tables(tabs["HEARTBEAT"]))
    if "PARAM_VALUE" in tabs:
        p = tabs["PARAM_VALUE"]
        cols: Columns = {"Name": p.columns["param_id"], "Value": p.num("param_value")}
        out["PARM"] = RawTable("PARM", p.time_s, cols)
    if "STATUSTEXT" in tabs:
        s = tabs["STATUSTEXT"]
        out["MSG"] = RawTable("MSG", s.time_s, {"Message": s.columns["text"]})
    raw.tables = out
    raw.mode_names = mode_names
    return raw

"""``mission-energy predict``: the energy of a mission, in this process or on a server.

Both paths take the same request and validation as ``POST /v1/predictions``. A MISSION_FILE
(.plan, .waypoints, .txt or .json) is read here in local mode and uploaded (``POST
/v1/predictions/upload``) with ``--server``. Both print the verdict, what was flown, the summary
and the energy per manoeuvre (:mod:`app.cli.output`). With ``--runs N`` it is a Monte-Carlo
prediction (:mod:`app.cli.montecarlo`). The server path (:mod:`app.cli.remote`) loads no
server-side module; the local path imports them when it runs.
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from app.cli.args import (
    UsageError,
    file_options,
    mission_flag,
    parse_home,
    parse_wind,
    request_fields,
)
from app.cli.errors import is_refusal, refusal
from app.cli.output import render
from app.predictions.schemas import MissionFileOptionsIn, PredictionCreate

if TYPE_CHECKING:
    from app.predictions.files import MissionFile

__all__ = ["add_parser", "build_request", "parse_disturbance", "run"]

#: Local mission files larger than this are refused.
MAX_FILE_BYTES = 50_000_000


def add_parser(sub: Any) -> argparse.ArgumentParser:
    """The ``predict`` sub-command's arguments (``--api-key`` is added by the caller)."""
    q: argparse.ArgumentParser = sub.add_parser("predict", help="predict the energy of a mission")
    q.add_argument("mission_file", nargs="?", type=Path,
                   help="mission file: .plan, .waypoints, .txt (QGC WPL 110) or .json")  # fmt: skip
    q.add_argument("--reference", help="an engine reference mission, e.g. long-survey")
    q.add_argument("--home", type=parse_home, help="LAT,LON[,ALT] for files without a home row")
    q.add_argument("--terrain-amsl", type=float, help="terrain height AMSL (m), terrain frames")
    q.add_argument("--vehicle", default="m690a", help="profile id, preset, or JSON params file")
    q.add_argument("--wind", type=parse_wind, help="SPEED@FROM, m/s and degrees, e.g. 7@225")
    q.add_argument("--turbulence", action=argparse.BooleanOptionalAction, default=None)
    q.add_argument("--seed", type=int,
                   help="with --runs the Monte-Carlo seed (default 0), else the turbulence seed")
    q.add_argument("--turbulence-seed", type=int, help="turbulence seed (u stream)")
    q.add_argument("--soc", type=float, default=100.0, help="initial state of charge (%%)")
    q.add_argument("--dt", type=float, help="integration step (s); default 0.001")
    q.add_argument("--fast", action="store_true", help="dt = 0.01 s (the fast mode)")
    q.add_argument("--output-rate", type=float, default=10.0, help="output samples per second")
    q.add_argument("--server", help="run on this server instead of locally")
    q.add_argument("--format", choices=("table", "json", "csv"), default="table")
    q.add_argument("--series", type=Path, help="write the time series to this CSV file")
    q.add_argument("--timeout", type=float, default=3600.0, help="seconds to wait (server)")
    q.add_argument("--reserve", type=float, default=20.0,
                   help="reserve SOC (%%) to land with: the verdict's, and the Monte-Carlo share")
    m = q.add_argument_group("Monte-Carlo")
    m.add_argument("--runs", type=int, help="fly N disturbed runs (Monte-Carlo)")
    m.add_argument("--scenario", help="a scenario preset (its mission, wind and disturbances), "
                   "e.g. long-survey-all")  # fmt: skip
    m.add_argument("--disturb", action="append", type=parse_disturbance, default=[],
                   metavar="NAME=[MEAN:]STD", help="a normal disturbance, e.g. mass_kg=0.1 or "
                   "wind_from_deg=0:15 (repeatable)")  # fmt: skip
    m.add_argument("--runs-csv", type=Path, help="write the per-run table to this CSV file")
    return q


def parse_disturbance(text: str) -> tuple[str, dict[str, float]]:
    """``"NAME=[MEAN:]STD"`` -> (name, {"mean": .., "std": ..})."""
    name, _, value = text.partition("=")
    mean, _, std = value.rpartition(":")
    try:
        return name.strip(), {"mean": float(mean or 0.0), "std": float(std)}
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected NAME=[MEAN:]STD, e.g. mass_kg=0.1, got "
                                         f"{text!r}") from None  # fmt: skip


def _is_monte_carlo(args: argparse.Namespace) -> bool:
    return args.runs is not None or args.scenario is not None or bool(args.disturb)


def _monte_carlo_request(args: argparse.Namespace) -> PredictionCreate:
    """The Monte-Carlo request of ``--runs``/``--scenario``/``--disturb`` (a scenario alone
    brings its mission and wind)."""
    from app.montecarlo.service import scenario_request
    from engine import SCENARIOS

    if args.series is not None:
        raise UsageError("--series: a Monte-Carlo run keeps no series; use --runs-csv")
    mc: dict[str, Any] = {"runs": args.runs, "seed": args.seed or 0,
                          "reserve_soc_pct": args.reserve}  # fmt: skip
    if args.scenario is not None:
        if args.scenario not in SCENARIOS:
            raise UsageError(f"--scenario: unknown; one of {', '.join(SCENARIOS)}")
        mc["scenario"] = args.scenario
        mc["runs"] = args.runs or SCENARIOS[args.scenario].runs
    if args.disturb:
        mc["disturbances"] = dict(args.disturb)
    if mc["runs"] is None:
        raise UsageError("--runs: give --runs N")
    scenario_only = args.scenario is not None and args.mission_file is None \
        and args.reference is None  # fmt: skip
    if scenario_only:
        mission = scenario_request(args.scenario)["mission"]
        fields = request_fields(args, mission_given=True)
    else:
        body, _ = _load(args)
        fields, mission = body.model_dump(exclude={"mission"}), body.mission.model_dump()
    return PredictionCreate.model_validate({**fields, "mission": mission, "monte_carlo": mc})


def _load(args: argparse.Namespace) -> tuple[PredictionCreate, MissionFile | None]:
    """The request, its mission file read here (local mode)."""
    from app.predictions.files import read_mission_file

    fields = request_fields(args)
    mission_file = None
    if args.reference is not None:
        mission: dict[str, Any] = {"type": "reference", "name": args.reference}
    else:
        data = Path(args.mission_file).read_bytes()
        options = MissionFileOptionsIn.model_validate(file_options(args))
        mission_file = read_mission_file(str(args.mission_file), data, max_bytes=MAX_FILE_BYTES,
                                         options=options)  # fmt: skip
        mission = mission_file.mission.model_dump()
    return PredictionCreate.model_validate({**fields, "mission": mission}), mission_file


def build_request(args: argparse.Namespace) -> PredictionCreate:
    """The prediction request the ``predict`` arguments describe."""
    return _load(args)[0]


def _run_local(args: argparse.Namespace) -> dict[str, Any]:
    from app.predictions import jobs as worker  # the prediction job, run in this process
    from app.predictions.flown import flown_of
    from app.predictions.service import prepare
    from app.settings import Settings

    body, mission_file = _load(args)
    prepared = prepare(session=None, settings=Settings(), body=body)
    result, run_time_s = worker.run_payload(prepared.payload)
    if args.series is not None:
        from engine import SERIES_COLUMNS

        with args.series.open("w", newline="", encoding="utf-8") as fh:
            writer = csv.writer(fh)
            writer.writerow(SERIES_COLUMNS)
            writer.writerows([repr(v) for v in row] for row in result.series.tolist())
    summary = worker.summary_of(result) | {
        "feasibility": worker.feasibility_of(result, prepared.payload),
        "flown": flown_of(prepared.payload)}  # fmt: skip
    return {"job_id": None, "status": "succeeded", "run_time_s": run_time_s,
            "summary": summary, "manoeuvres": worker.manoeuvres_of(result),
            "warnings": _warnings(mission_file, prepared.payload)}  # fmt: skip


def _warnings(mission_file: MissionFile | None, payload: dict[str, Any]) -> list[str]:
    """The mission file's warnings for the vehicle flown (a spline's names its model)."""
    from app.missions.convert import spline_warnings

    if mission_file is None:
        return []
    return spline_warnings(mission_file.warnings, payload["vehicle"]["autopilot"]["navigation"])


def _run(args: argparse.Namespace) -> dict[str, Any]:
    if _is_monte_carlo(args):
        from app.cli import montecarlo

        body = _monte_carlo_request(args)
        return montecarlo.run_server(body, args) if args.server else \
            montecarlo.run_local(body, args)  # fmt: skip
    if args.server:
        from app.cli.remote import run_on_server

        return run_on_server(args)
    return _run_local(args)


def run(args: argparse.Namespace) -> int:
    """Run ``predict``: 0 succeeded, 1 the flight failed, 2 bad input or no answer."""
    try:
        t0 = time.perf_counter()
        out = _run(args)
        out["wall_time_s"] = time.perf_counter() - t0
    except Exception as exc:
        if not is_refusal(exc):
            raise
        sys.stderr.write(f"error: {refusal(exc, mission_flag(args))}\n")
        return 2
    for warning in out.get("warnings") or []:
        sys.stderr.write(f"warning: {warning}\n")
    if _is_monte_carlo(args):
        from app.cli import montecarlo

        sys.stdout.write(montecarlo.render(out, args.format) + "\n")
    else:
        sys.stdout.write(render(out, args.format) + "\n")
    return 0 if out["status"] == "succeeded" else 1

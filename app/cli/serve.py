"""``mission-energy serve``: the HTTP service under uvicorn (127.0.0.1 unless API keys are
required, see docs/security.md)."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> None:
    """The ``serve`` sub-command's arguments."""
    s = sub.add_parser("serve", help="run the HTTP service (uvicorn)")
    s.add_argument("--host", default="127.0.0.1")
    s.add_argument("--port", type=int, default=8000)
    s.add_argument("--workers", type=int, help="engine worker processes")
    s.add_argument("--data-dir", type=Path, help="folder of the SQLite database")
    s.add_argument("--log-level", default="info")
    s.add_argument("--auth", choices=("off", "required"),
                   help="API keys required or not (default: MISSION_ENERGY_AUTH, else off)")
    s.add_argument("--insecure-no-auth", action="store_true",
                   help="listen beyond 127.0.0.1 without API keys (anyone reaching it may "
                   "read and delete everything)")  # fmt: skip


def run(args: argparse.Namespace) -> int:
    from app.cli.keys import is_loopback
    from app.settings import ExecutorKind, Settings

    overrides: dict[str, Any] = {}
    if args.workers:
        overrides["worker_processes"] = args.workers
    if args.data_dir:
        overrides["data_dir"] = args.data_dir
    if args.auth:
        overrides["auth"] = args.auth
    settings = Settings(**overrides)
    if settings.auth != "required" and not is_loopback(args.host) and not args.insecure_no_auth:
        sys.stderr.write(f"error: refusing to listen on {args.host} without API keys: set "
                         "MISSION_ENERGY_AUTH=required (or --auth required) and create a key "
                         "with 'mission-energy keys create --tenant NAME', or pass "
                         "--insecure-no-auth\n")  # fmt: skip
        return 2
    if settings.executor is ExecutorKind.process:  # the workers import while this process does
        from app.system.prestart import prestart

        prestart(settings.worker_processes, settings.warm_up)
    import uvicorn

    from app.main import create_app

    app = create_app(settings)
    uvicorn.run(app, host=args.host, port=args.port, log_level=args.log_level,
                timeout_keep_alive=math.ceil(settings.keep_alive_s))  # fmt: skip
    return 0

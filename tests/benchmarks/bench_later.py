"""The 4-lane kernel compiled after ``/ready`` (issue 15, docs/performance.md §5e): what a first
start's background compile costs and what it gives.

A real ``mission-energy serve`` (2 workers, ``--log-level info``, its log in a file) on an empty
``NUMBA_CACHE_DIR``: the seconds to ``/ready`` 200; then a Monte-Carlo of 8 runs through the API
(``POST /v1/predictions``, polled to its end every 20 ms), one every ``--gap`` s while the
kernel compiles in the background (``during``); the time from ``workers ready`` to the background
compile's end (the server's log: both counted from the executor's start); then, once the
workers have loaded it (their log lines, a few Monte-Carlos later), ``--repeats`` more
(``after``: its 4-lane calls). The same run on a server without the background compile (an
older checkout: ``cd OLD && PYTHONPATH=OLD python NEW/tests/benchmarks/bench_later.py``, whose
server then is OLD's) has no ``during`` and its ``after`` flies no 4-lane calls: the "before".
Wall times of the Monte-Carlo (each also with the server's CPU seconds over it: the server
and its workers, from ``/proc``) and the load average, as JSON.

Run: ``python tests/benchmarks/bench_later.py [--dt 0.001] [--repeats 5] [--workers 2]
[--gap 1.0]``.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from statistics import median
from typing import Any

import httpx

_BACKGROUND = re.compile(r"compiling kernel groups \w+ in the background")
_DONE = re.compile(r"kernel group \w+ compiled in the background in ([\d.]+) s .*, done "
                   r"\+([\d.]+) s after the executor's start")  # fmt: skip
_READY = re.compile(r"workers ready in ([\d.]+) s")
_LOADED = re.compile(r"worker \d+: kernel groups \w+ loaded after the background compile")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _tree_cpu_s(pid: int) -> float:
    """CPU seconds (user + system) of ``pid`` and its living descendants (``/proc``)."""
    tick = os.sysconf("SC_CLK_TCK")
    total, todo = 0.0, [pid]
    while todo:
        p = todo.pop()
        try:
            fields = Path(f"/proc/{p}/stat").read_text().rsplit(")", 1)[1].split()
            total += (int(fields[11]) + int(fields[12])) / tick
            for task in Path(f"/proc/{p}/task").iterdir():
                children = (task / "children").read_text().split()
                todo.extend(int(c) for c in children)
        except (OSError, ValueError, IndexError):
            continue
    return total


def _monte_carlo(http: httpx.Client, body: dict[str, Any], pid: int) -> tuple[float, float]:
    """One Monte-Carlo to its end: wall s, the server's CPU s over it."""
    c0, t0 = _tree_cpu_s(pid), time.perf_counter()
    r = http.post("/v1/predictions", json=body)
    assert r.status_code == 202, r.text
    while (job := http.get(f"/v1/jobs/{r.json()['id']}").json())["status"] not in (
            "succeeded", "failed", "cancelled"):  # fmt: skip
        time.sleep(0.02)
    assert job["status"] == "succeeded", job
    return time.perf_counter() - t0, _tree_cpu_s(pid) - c0


def measure(dt_s: float, repeats: int, workers: int, gap_s: float) -> dict[str, Any]:
    body = {"mission": {"type": "reference", "name": "short-triangle"}, "options": {"dt_s": dt_s},
            "monte_carlo": {"runs": 8, "seed": 3,
                            "disturbances": {"wind_speed_m_s": {"std": 1.0}}}}  # fmt: skip
    out: dict[str, Any] = {"load_average": [round(x, 2) for x in os.getloadavg()]}
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "serve.log"
        env = dict(os.environ, MISSION_ENERGY_DISPATCH_POLL_S="0.05",
                   NUMBA_CACHE_DIR=str(Path(tmp) / "cache"))  # fmt: skip
        port = _free_port()
        t0 = time.perf_counter()
        with open(log, "wb") as f:
            proc = subprocess.Popen(
                [sys.executable, "-m", "app.cli", "serve", "--port", str(port), "--workers",
                 str(workers), "--data-dir", str(Path(tmp) / "data"), "--log-level", "info"],
                env=env, start_new_session=True, stdout=f, stderr=subprocess.STDOUT,
            )  # fmt: skip
        try:
            with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=600.0) as http:
                while True:
                    try:
                        if http.get("/ready").status_code == 200:
                            break
                    except httpx.HTTPError:
                        pass
                    assert proc.poll() is None and time.perf_counter() - t0 < 600, log.read_text()
                    time.sleep(0.1)
                out["cold_ready_s"] = time.perf_counter() - t0
                time.sleep(1.0)  # the background compile's first line, if this server has one
                during = []
                if _BACKGROUND.search(log.read_text()):
                    while not _DONE.search(log.read_text()):
                        during.append(_monte_carlo(http, body, proc.pid))
                        time.sleep(gap_s)  # a request now and then, not a saturating stream
                        assert time.perf_counter() - t0 < 900, log.read_text()
                    done = _DONE.search(log.read_text())
                    assert done is not None
                    ready = _READY.search(log.read_text())
                    assert ready is not None
                    out["background_compile_s"] = float(done.group(1))
                    out["ready_to_compiled_s"] = float(done.group(2)) - float(ready.group(1))
                    for _ in range(10):  # until every worker has noticed and loaded it
                        if len(_LOADED.findall(log.read_text())) >= workers:
                            break
                        _monte_carlo(http, body, proc.pid)
                        time.sleep(1.0)
                else:
                    _monte_carlo(http, body, proc.pid)  # as the other side's loading round
                out["workers_loaded"] = len(_LOADED.findall(log.read_text()))
                after = [_monte_carlo(http, body, proc.pid) for _ in range(repeats)]
        finally:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
    for name, values in (("during", during), ("after", after)):
        out[f"{name}_n"] = len(values)
        if values:
            if len(values) <= 20:
                out[f"{name}_wall_s"] = [round(w, 3) for w, _ in values]
            out[f"{name}_median_wall_s"] = round(median(w for w, _ in values), 3)
            out[f"{name}_median_cpu_s"] = round(median(c for _, c in values), 3)
    out["load_average_after"] = [round(x, 2) for x in os.getloadavg()]
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--dt", type=float, default=0.001)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--gap", type=float, default=1.0,
                        help="seconds between the Monte-Carlos during the compile")  # fmt: skip
    a = parser.parse_args()
    print(json.dumps(measure(a.dt, a.repeats, a.workers, a.gap)))


if __name__ == "__main__":
    main()

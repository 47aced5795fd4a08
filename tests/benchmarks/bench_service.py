"""Service benchmark: how soon ``serve`` is ready on a cold and on a warm numba cache, warm
end-to-end latency of one long-mission prediction over HTTP versus the engine alone, throughput
(jobs/s) with 2 workers, and how soon a cancelled running job frees its worker (cancel answered
-> the next queued job running).

Cold start: ``mission-energy serve`` with 2 workers and ``NUMBA_CACHE_DIR`` a fresh, empty
folder (as on a fresh clone), from the process start until ``/ready`` answers 200 (polled every
0.1 s); warm start: the same again on the cache the cold start filled.

Compile profile (``--compile-profile``): where a cold start's compile goes. In a fresh
interpreter on an empty ``NUMBA_CACHE_DIR``: the imports a warm-up process pays, then each kernel
group of ``app.system.warmup`` one after another (wall and CPU seconds, signatures compiled);
then the same groups in ``compile_processes()`` processes at once, as the server does, on
another empty cache.

Start profile (``--profile``): where a start's time goes between ``serve`` and ``/ready`` 200,
cold and warm as above: the server's log (``--log-level info``) read as it comes, each line
stamped with the seconds since ``serve`` started: the server up (uvicorn's ``Started server
process``: the imports and ``create_app``), the executor's start, each kernel group compiled,
each worker's start, imports done and warm (the executor logs them), ``workers ready`` and
``/ready`` 200 (JSON).

Run: ``python tests/benchmarks/bench_service.py [--dt 0.01] [--jobs 8] [--json]
[--start-only] [--compile-profile] [--profile]`` (or ``pytest -m benchmark
tests/benchmarks/bench_service.py -s``).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import re
import resource
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from statistics import median

import pytest

from app.client import Client
from engine.api import SimOptions, simulate
from engine.presets import M690A
from engine.reference import REFERENCE_MISSIONS


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _start(data_dir: Path, workers: int,
           env: dict[str, str] | None = None) -> tuple[subprocess.Popen[bytes], str, float]:
    """Start ``serve``; returns the process, its URL and the seconds until ``/ready`` was 200."""
    port = _free_port()
    env = dict(os.environ, MISSION_ENERGY_DISPATCH_POLL_S="0.05", **(env or {}))
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "serve", "--port", str(port), "--workers",
         str(workers), "--data-dir", str(data_dir), "--log-level", "warning"],
        env=env, start_new_session=True,
    )  # fmt: skip
    url = f"http://127.0.0.1:{port}"
    with Client(url, timeout_s=5.0) as api:
        while time.perf_counter() - t0 < 600.0 and proc.poll() is None:
            try:
                if api.ready()["status"] == "ready":
                    return proc, url, time.perf_counter() - t0
            except Exception:
                time.sleep(0.1)
    status = proc.poll()
    with contextlib.suppress(ProcessLookupError):  # its workers too (a session of its own)
        os.killpg(proc.pid, signal.SIGKILL)
    if status is not None:
        raise RuntimeError(f"server exited with status {status} before it was ready")
    raise RuntimeError("server did not become ready in 600 s")


def _stop(proc: subprocess.Popen[bytes]) -> None:
    proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(timeout=30)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)


def _cancel_latency_s(api: Client, repeats: int) -> float:
    """Median time from the cancel's answer to the next queued job running (both workers busy
    with long jobs, polled every 2 ms)."""
    long = {"mission": {"type": "reference", "name": "long-survey"},
            "options": {"dt_s": 0.0001, "output_rate_hz": 1.0}}  # fmt: skip
    short = {"mission": {"type": "reference", "name": "short-triangle"},
             "options": {"dt_s": 0.01}}  # fmt: skip
    latencies = []
    for _ in range(repeats):
        busy = [api.predict(long).id for _ in range(2)]
        following = api.predict(short).id
        while any(api.get_job(i).simulated_time_s is None for i in busy):
            time.sleep(0.01)
        api.cancel_job(busy[0])
        t0 = time.perf_counter()
        while api.get_job(following).status == "queued":
            time.sleep(0.002)
        latencies.append(time.perf_counter() - t0)
        api.cancel_job(busy[1])
        api.wait_for_job(following, poll_s=0.01)
    return median(latencies)


def _children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def start_times(workers: int = 2) -> dict[str, float]:
    """Seconds from ``serve`` to ``/ready`` 200 on a fresh numba cache, then on the same again;
    and the CPU seconds the server and its processes spent from start to stop (stopped at once
    once ready: a figure the machine's load changes less than the wall clock)."""
    out = {}
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as tmp:
        for name in ("cold_start", "warm_start"):
            cpu0 = _children_cpu_s()
            proc, _, ready_s = _start(Path(tmp) / name, workers, {"NUMBA_CACHE_DIR": cache})
            _stop(proc)
            out[f"{name}_ready_s"] = ready_s
            out[f"{name}_cpu_s"] = _children_cpu_s() - cpu0
    return out


_STAMPED = [  # what --profile reads from the log: name, pattern (a group: a name's suffix)
    ("server_up", re.compile(r"Started server process")),
    ("executor_start", re.compile(r"starting \d+ worker processes")),
    ("compile_start", re.compile(r"compiling kernels in \d+ process")),
    ("group_", re.compile(r"kernel group (\w+) compiled in")),
    ("compiled", re.compile(r"kernels compiled in [\d.]+ s")),
    ("loading", re.compile(r"loading compiled kernels")),
    ("app_startup_complete", re.compile(r"Application startup complete")),
    ("workers_ready", re.compile(r"workers ready in")),
]
_WORKER_LINE = re.compile(r"worker (\d+) warm: (\d+) kernel signatures loaded from the cache, "
                          r"(\d+) compiled(?: \(a compile process\))?; started ([-+][\d.]+) s, "
                          r"imported ([-+][\d.]+) s, warm ([-+][\d.]+) s")  # fmt: skip


def _profiled_start(data_dir: Path, workers: int, env: dict[str, str]) -> dict[str, object]:
    """Start ``serve`` at log level info, stamp each log line as it comes (seconds since the
    start), stop it once ``/ready`` is 200; the phases found in the log."""
    port = _free_port()
    env = dict(os.environ, MISSION_ENERGY_DISPATCH_POLL_S="0.05", PYTHONUNBUFFERED="1", **env)
    cpu0 = _children_cpu_s()
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "serve", "--port", str(port), "--workers",
         str(workers), "--data-dir", str(data_dir), "--log-level", "info"],
        env=env, start_new_session=True, stderr=subprocess.STDOUT, stdout=subprocess.PIPE,
    )  # fmt: skip
    lines: list[tuple[float, str]] = []

    def read() -> None:
        assert proc.stdout is not None
        for raw in proc.stdout:
            lines.append((time.perf_counter() - t0, raw.decode(errors="replace").rstrip()))

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    ready_s = None
    with Client(f"http://127.0.0.1:{port}", timeout_s=5.0) as api:
        while time.perf_counter() - t0 < 600.0 and ready_s is None:
            try:
                if api.ready()["status"] == "ready":
                    ready_s = time.perf_counter() - t0
            except Exception:
                time.sleep(0.05)
    _stop(proc)
    reader.join(timeout=10)
    out: dict[str, object] = {"ready_200_s": ready_s, "cpu_s": _children_cpu_s() - cpu0}
    for at, line in lines:
        for name, pattern in _STAMPED:
            if (m := pattern.search(line)) and (name + "".join(m.groups()) + "_s") not in out:
                out[name + "".join(m.groups()) + "_s"] = round(at, 2)
    start = out.get("executor_start_s")
    workers_out = []
    for _, line in lines:
        if (m := _WORKER_LINE.search(line)) and isinstance(start, float):
            pid, loaded, compiled, *times = m.groups()
            workers_out.append({"pid": int(pid), "loaded": int(loaded), "compiled": int(compiled),
                                **{k: round(start + float(v), 2) for k, v in
                                   zip(("started_s", "imported_s", "warm_s"), times,
                                       strict=True)}})  # fmt: skip
    out["workers"] = workers_out
    if ready_s is None:
        out["log_tail"] = [line for _, line in lines[-20:]]
    return out


def start_profile(workers: int = 2) -> dict[str, object]:
    """The phases of a cold start (empty numba cache), then of a warm one on that cache."""
    out: dict[str, object] = {}
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as tmp:
        for name in ("cold", "warm"):
            out[name] = _profiled_start(Path(tmp) / name, workers, {"NUMBA_CACHE_DIR": cache})
    return out


_PROFILE = """
import json, sys, time
t0, c0 = time.perf_counter(), time.process_time()
import numpy, numba  # noqa: E401
t1 = time.perf_counter()
import engine
t2 = time.perf_counter()
import app.worker
from app.system import warmup
out = {"import_numpy_numba_s": t1 - t0, "import_engine_s": t2 - t1,
       "import_app_worker_s": time.perf_counter() - t2,
       "import_cpu_s": time.process_time() - c0, "groups": {}}
for name in warmup.GROUPS:
    c = time.process_time()
    r = warmup.warm_group(name)
    out["groups"][name] = {"wall_s": r["seconds"], "cpu_s": time.process_time() - c,
                           "compiled": r["compiled"], "loaded": r["loaded"]}
# numba's compile timers per signature (seconds in the compiler, callees' compiles included)
from numba.core.dispatcher import Dispatcher
seen, rows = set(), []
for mod in [m for n, m in list(sys.modules.items()) if n.startswith("engine") and m]:
    for d in [v for v in vars(mod).values() if isinstance(v, Dispatcher) and id(v) not in seen]:
        seen.add(id(d))
        for sig, cres in d.overloads.items():
            timers = (cres.metadata or {}).get("timers", {})
            lanes = [str(t) for t in sig if "Literal[int]" in str(t)]
            rows.append([d.py_func.__qualname__ + (f"[{lanes[-1][13:-1]}]" if lanes else ""),
                         round(timers.get("compiler_lock", 0.0), 2),
                         round(timers.get("llvm_lock", 0.0), 2)])
out["signatures_per_function"] = {}
for name, _, _ in rows:
    base = name.split("[")[0]
    out["signatures_per_function"][base] = out["signatures_per_function"].get(base, 0) + 1
out["compile_s_top"] = sorted(rows, key=lambda r: -r[1])[:12]
print(json.dumps(out))
"""


def compile_profile() -> dict[str, object]:
    """The imports and each kernel group's first call one after another in one fresh process
    (empty cache), then all groups in parallel processes as the server compiles them."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    from app.system import warmup

    out: dict[str, object] = {}
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        done = subprocess.run([sys.executable, "-c", _PROFILE], env=env, check=True,
                              capture_output=True, text=True)  # fmt: skip
        out["sequential"] = json.loads(done.stdout.strip().splitlines()[-1])
    with tempfile.TemporaryDirectory() as cache:
        os.environ["NUMBA_CACHE_DIR"] = cache  # the spawned processes inherit it
        n = warmup.compile_processes()
        t0 = time.perf_counter()
        with ProcessPoolExecutor(n, mp_context=mp.get_context("spawn")) as pool:
            reports = [f.result() for f in warmup.compile_groups(pool)]
        out["parallel"] = {"processes": n, "wall_s": time.perf_counter() - t0,
                           "groups": {r["group"]: {"pid": r["pid"], "wall_s": r["seconds"],
                                                   "cpu_s": r["cpu_s"],
                                                   "compiled": r["compiled"],
                                                   "loaded": r["loaded"]} for r in reports},
                           **warmup.summarize(reports)}  # fmt: skip
        del os.environ["NUMBA_CACHE_DIR"]
    return out


def _load_average() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()]


def run(dt_s: float = 0.01, n_jobs: int = 8, repeats: int = 5,
        quiet: bool = False) -> dict[str, float]:  # fmt: skip
    """Measure (and print unless ``quiet``); returns the figures."""
    ref = REFERENCE_MISSIONS["long-survey"]
    options = SimOptions(dt_s=dt_s)
    simulate(ref.mission, M690A, ref.wind, options)  # warm this process
    engine_s = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        simulate(ref.mission, M690A, ref.wind, options)
        engine_s.append(time.perf_counter() - t0)
    body = {"mission": {"type": "reference", "name": "long-survey"}, "options": {"dt_s": dt_s}}
    with tempfile.TemporaryDirectory() as tmp:
        proc, url, _ = _start(Path(tmp), workers=2)
        try:
            with Client(url, timeout_s=600.0) as api:
                api.predict(body, wait=True)  # warm path
                http_s = []
                for _ in range(repeats):
                    t0 = time.perf_counter()
                    job = api.predict(body, wait=True)
                    if job.status != "succeeded":
                        job = api.wait_for_job(job.id, poll_s=0.01)
                    http_s.append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                ids = [api.predict(body).id for _ in range(n_jobs)]
                done = [api.wait_for_job(i, poll_s=0.02) for i in ids]
                batch_s = time.perf_counter() - t0
                assert all(j.status == "succeeded" for j in done)
                cancel_s = _cancel_latency_s(api, repeats)
        finally:
            _stop(proc)
    out = {"engine_s": median(engine_s), "http_s": median(http_s),
           "jobs_per_s": n_jobs / batch_s, "cancel_to_next_s": cancel_s}  # fmt: skip
    if quiet:
        return out
    print(f"long-survey, dt = {dt_s:g} s ({os.cpu_count()} CPUs)")
    print(f"  engine in-process      {out['engine_s'] * 1e3:9.1f} ms (median of {repeats})")
    print(f"  HTTP end to end, warm  {out['http_s'] * 1e3:9.1f} ms (submit with Prefer: wait)")
    print(f"  service overhead       {(out['http_s'] - out['engine_s']) * 1e3:9.1f} ms")
    print(f"  throughput, 2 workers  {out['jobs_per_s']:9.2f} jobs/s ({n_jobs} jobs)")
    print(f"  cancel -> next job     {out['cancel_to_next_s'] * 1e3:9.1f} ms (running job, "
          f"median of {repeats})")
    return out


@pytest.mark.benchmark
def test_bench_service() -> None:
    figures = run()
    assert figures["http_s"] >= figures["engine_s"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--dt", type=float, default=0.01)
    parser.add_argument("--jobs", type=int, default=8)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--json", action="store_true", help="print one JSON object only")
    parser.add_argument("--start-only", action="store_true",
                        help="only the cold and warm start times")  # fmt: skip
    parser.add_argument("--compile-profile", action="store_true",
                        help="only where a cold compile's time goes (JSON)")  # fmt: skip
    parser.add_argument("--profile", action="store_true",
                        help="only where a cold and a warm start's time goes (JSON)")  # fmt: skip
    a = parser.parse_args()
    load_before = _load_average()
    if a.profile:
        phases = start_profile()
        phases["load_average"], phases["load_average_after"] = load_before, _load_average()
        print(json.dumps(phases, indent=1))
        return
    if a.compile_profile:
        profile = compile_profile()
        profile["load_average"], profile["load_average_after"] = load_before, _load_average()
        profile["cpus"] = os.cpu_count()
        print(json.dumps(profile, indent=1))
        return
    figures: dict[str, object] = dict(start_times())
    if not a.json:
        print(f"serve -> /ready 200, 2 workers: cold (empty numba cache) "
              f"{figures['cold_start_ready_s']:.1f} s, warm {figures['warm_start_ready_s']:.1f} s")
    if not a.start_only:
        figures.update(run(a.dt, a.jobs, a.repeats, quiet=a.json))
    figures["load_average"] = load_before
    figures["load_average_after"] = _load_average()
    figures["cpus"] = os.cpu_count()
    if a.json:
        print(json.dumps(figures))


if __name__ == "__main__":
    main()

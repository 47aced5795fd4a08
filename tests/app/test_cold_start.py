"""A first start compiles the kernels once, in parallel, and says so (issues 14 and 15).

A real ``mission-energy serve`` with two workers on an empty ``NUMBA_CACHE_DIR`` (a fresh
clone): the log says ``compiling kernels in N processes`` (one per CPU), a line per kernel
group (``app.system.warmup.GROUPS``) naming the process that compiled it, then ``workers
ready``; ``/ready`` is 503 "workers warming up" until then and 200 after. The compile processes
are the workers (issue 15: no second pool started, no second import of everything), started
by ``serve`` before its own imports, each compiling a group as its first task (the worker
lines say they started before the executor did, the first groups' lines that they were the
workers' first task): the workers' pids are the pids of the group lines, and each worker
reports (numba's dispatcher cache statistics, :func:`app.system.kernels.worker_report`) that
it compiled exactly what its groups compiled and loaded the others' from the cache; the marker
records a full compile
(nothing loaded from before). With the start before, where a new pool of workers loaded the
kernels after the compile processes had been killed, the pids differ and the workers compiled
nothing. A second start on the same cache loads and compiles nothing, and a fresh worker on
that cache then serves requests reaching every kernel (a prediction with its go / no-go and
point of no return, a batch of 20 runs at another step, an open-loop replay) without compiling
anything (for the compile processes reused as workers: ``tests/app/test_executor_start.py``).

After the first start's ``/ready`` (issue 15, ``app.system.later``): ``/ready`` stays 200 while
the 4-lane kernel compiles in a process of its own (neither a worker nor a compile process),
once; Monte-Carlos of 8 runs through the API then reach workers that load it (their log lines:
0 compiled) and fly 4-lane calls; the marker lists it. The warm start's workers load it at
their warm-up (and nothing is compiled in the background), and the fresh worker's batch of 20
runs flies its 4 left-over runs in a 4-lane call, loaded, not compiled.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import re
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest

from app import worker
from app.system import kernels, warmup
from tests.app.servers import Server
from tests.app.test_job_boundary import OLD_PAYLOAD

pytestmark = pytest.mark.slow

_WORKER = re.compile(r"worker (\d+) warm: (\d+) kernel signatures loaded from the cache, (\d+) "
                     r"compiled")  # fmt: skip
_GROUP = re.compile(r"kernel group (\w+) compiled in [\d.]+ s by process (\d+) \((\d+) kernel "
                    r"signatures compiled, (\d+) loaded from the cache\)")  # fmt: skip
_BEGUN = re.compile(r"kernel group (\w+) compiled .*, begun ([-+][\d.]+) s after the executor's "
                    r"start( \(the worker's first task\))?")  # fmt: skip
_STARTED = re.compile(r"worker \d+ warm: .*; started ([-+][\d.]+) s, imported ([-+][\d.]+) s, "
                      r"warm ([-+][\d.]+) s after the executor's start")  # fmt: skip
_LATER = re.compile(r"kernel group quad compiled in the background in [\d.]+ s by process (\d+) "
                    r"\((\d+) kernel signatures compiled, (\d+) loaded from the cache\)")
_LOADED = re.compile(r"worker (\d+): kernel groups quad loaded after the background compile in "
                     r"[\d.]+ s \((\d+) kernel signatures loaded from the cache, (\d+) compiled\)")
#: A Monte-Carlo of 8 runs: two 4-lane calls where a worker flies them (engine.batch.work_plan).
_MC8 = {"mission": {"type": "reference", "name": "short-triangle"}, "options": {"dt_s": 0.01},
        "monte_carlo": {"runs": 8, "seed": 3, "disturbances": {"wind_speed_m_s": {"std": 1.0}}}}
_COMPILED = re.compile(r"kernels compiled in [\d.]+ s by (\d+) processes \((\d+) kernel signatures "
                       r"compiled, (\d+) loaded from an earlier cache")  # fmt: skip


def _serve_until_ready(tmp: Path, cache: Path, name: str,
                       then: Callable[[Server, Path], None] | None = None,
                       ) -> tuple[list[dict[str, Any]], str]:  # fmt: skip
    """Start a 2-worker server, poll /ready until 200 (then ``then(server, log)``); the 503
    bodies seen and the log."""
    log = tmp / f"{name}.log"
    server = Server(tmp / name, env={"NUMBA_CACHE_DIR": str(cache)}, workers=2,
                    log_level="info", log_path=log)  # fmt: skip
    not_ready: list[dict[str, Any]] = []
    try:
        server.wait_up()
        deadline = time.monotonic() + 600
        with httpx.Client(base_url=server.url, timeout=5.0) as http:
            while time.monotonic() < deadline:
                assert server.proc.poll() is None, log.read_text()
                r = http.get("/ready")
                if r.status_code == 200:
                    assert r.json()["status"] == "ready"
                    break
                assert r.status_code == 503, r.text
                assert r.headers["content-type"].startswith("application/problem+json")
                not_ready.append(r.json())
                time.sleep(0.2)
            else:
                raise AssertionError("not ready in 600 s")
        if then is not None:
            then(server, log)
    finally:
        server.stop()
    return not_ready, log.read_text()


def _monte_carlo(http: httpx.Client) -> None:
    """A Monte-Carlo of 8 runs through the API, to its end."""
    r = http.post("/v1/predictions", json=_MC8)
    assert r.status_code == 202, r.text
    deadline = time.monotonic() + 300
    while (job := http.get(f"/v1/jobs/{r.json()['id']}").json())["status"] not in (
            "succeeded", "failed", "cancelled"):  # fmt: skip
        assert time.monotonic() < deadline, job
        time.sleep(0.1)
    assert job["status"] == "succeeded", job


def _after_ready(server: Server, log: Path) -> None:
    """After a cold start's /ready: /ready stays 200 while the 4-lane kernel compiles in the
    background (bounded wait for its line); then Monte-Carlos of 8 runs until a worker has
    noticed and loaded it (its line), and two more (the 4-lane calls of that worker)."""
    deadline = time.monotonic() + 300
    with httpx.Client(base_url=server.url, timeout=60.0) as http:
        while not _LATER.search(log.read_text()):
            assert server.proc.poll() is None and time.monotonic() < deadline, log.read_text()
            assert http.get("/ready").status_code == 200
            time.sleep(0.5)
        for _ in range(8):
            _monte_carlo(http)
            if _LOADED.search(log.read_text()):
                break
            time.sleep(1.0)  # the load thread of the worker that noticed
        for _ in range(2):
            _monte_carlo(http)


def _workers(log: str) -> dict[int, tuple[int, int]]:
    return {int(pid): (int(loaded), int(compiled)) for pid, loaded, compiled in
            _WORKER.findall(log)}  # fmt: skip


def _prestarted(log: str) -> None:
    """The workers started before the executor did: ``serve`` spawned them before importing
    the app (``app.system.prestart``), so their imports ran beside the server's (and on a warm
    cache their loading too: warm may be before the executor's start as well)."""
    times = [tuple(map(float, t)) for t in _STARTED.findall(log)]
    assert len(times) == 2, log
    assert all(started < 0 and started < imported <= warm for started, imported, warm in times)


def _requests() -> dict[str, Any]:
    """In a fresh worker: requests that reach every kernel; then what this process compiled."""
    from engine import M690A, MissionSpec, SimOptions, WindSpec, open_loop_power, simulate_batch

    result = worker.run_job("prediction", {**OLD_PAYLOAD, "point_of_no_return": True})
    assert "error" not in result and result["summary"]["outcome"] == "completed", result
    mission = MissionSpec(np.array([[0.0, 0.0, -5.0], [20.0, 0.0, -5.0]]))
    winds = [WindSpec(speed_m_s=3.0, turbulence=i % 2 == 0, seeds=(i, i + 1, i + 2))
             for i in range(20)]  # fmt: skip
    batch = simulate_batch(mission, [M690A] * 20, winds, SimOptions(dt_s=0.002), threads=2)
    assert len(batch) == 20  # one block of 16 and a 4-lane call (engine.batch.work_plan)
    n = 400
    t = np.arange(n) * 0.05
    euler = np.column_stack([0.02 * np.sin(t), 0.03 * np.cos(t), 0.1 * t])
    vel = np.column_stack([5.0 * np.ones(n), np.zeros(n), -0.5 * np.sin(t)])
    replay = open_loop_power(t, euler, vel, M690A, wind_ned_m_s=(1.0, 2.0, 0.0),
                             airborne=t > 1.0, initial_soc=0.9, moments=False)  # fmt: skip
    assert np.isfinite(replay.total_energy_j)
    return kernels.worker_report(keys=True)


def test_first_start_compiles_once_and_says_so(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    cache = tmp_path / "numba-cache"  # empty: nothing compiled yet
    n_compilers = warmup.compile_processes(min(len(warmup.GROUPS), 2))  # 2 workers

    not_ready, log = _serve_until_ready(tmp_path, cache, "cold", _after_ready)
    assert not_ready, "no 503 seen while the kernels compiled"
    for body in not_ready:
        assert body["status"] == 503 and body["state"] == "warming_up", body
        assert body["detail"].startswith("workers warming up: "), body
    plural = "es" if n_compilers > 1 else ""
    detail = f"compiling kernels in {n_compilers} process{plural} (first start; about"
    assert any(b["phase"] == "compiling_kernels" and detail in b["detail"]
               for b in not_ready), not_ready  # fmt: skip
    # And how far it got, while the others still compile: some group done, not all. (Not "1
    # of 3" in particular: the block and single-run groups, compiled side by side, may end
    # within one 0.2 s poll of each other (14.0 and 14.3 s after the executor's start in a
    # fresh_serve.sh run); "2 of 3" then lasts while the open-loop group compiles, ~1.4 s.)
    n_groups = len(warmup.GROUPS)
    partial = {f"; {k} of {n_groups} groups compiled" for k in range(1, n_groups)}
    assert any(b["detail"].endswith(tuple(partial)) for b in not_ready), not_ready

    compiling = log.index(detail)
    assert compiling < log.index("workers ready in"), log
    groups = {g: (int(pid), int(c), int(n)) for g, pid, c, n in _GROUP.findall(log)}
    assert set(groups) == set(warmup.GROUPS), log
    compiler_pids = {pid for pid, _, _ in groups.values()}
    assert len(compiler_pids) == n_compilers, log  # compiled in parallel, one process per CPU
    assert all(c > 0 for _, c, _ in groups.values()), log
    (total,) = _COMPILED.findall(log)
    assert int(total[0]) == n_compilers and int(total[1]) == sum(c for _, c, _ in groups.values())
    assert int(total[2]) == 0, log  # nothing was in the cache before
    workers = _workers(log)
    assert len(workers) == 2 and compiler_pids <= set(workers), log  # the same processes
    assert (f"each of the {n_compilers} compile processes loads the groups it did not compile "
            f"and serves as a worker; {2 - n_compilers} more start") in log, log  # fmt: skip
    for pid, (loaded, compiled_by_worker) in workers.items():  # compiled its groups, loaded
        assert compiled_by_worker == sum(c for p, c, _ in groups.values() if p == pid), log
        assert loaded > 0 or n_compilers == 1, log  # ... the others' groups from the cache
    assert "itself although the cache" not in log, log
    _prestarted(log)
    first = {g for g, _, early in _BEGUN.findall(log) if early}  # by the workers serve started,
    assert first == set(list(warmup.GROUPS)[:n_compilers]), log  # as their first task
    first_worker = _WORKER.search(log)
    assert first_worker and log.index("kernels compiled in") < first_worker.start(), log
    (folder,) = [p for p in cache.iterdir() if p.is_dir()]
    (marker_file,) = folder.glob(f"{kernels.MARKER}-*.json")
    marker = json.loads(marker_file.read_text())
    assert marker["full"] is True and marker["loaded"] == 0, marker
    assert marker["compiled"] == int(total[1]) and marker["processes"] == n_compilers, marker
    # Every kernel compiled once per lane count (1 and 16), none once per literal argument
    # (issue 15: loop._finish had 4 signatures, wind._dryden_start and _dryden_step 3) but the
    # two kept on purpose (warmup.signature_counts): autopilot._slew (8) and _shape (6).
    kept = {"engine.core.autopilot._shape": 6, "engine.core.autopilot._slew": 8}
    assert marker["specialised"] == kept, marker
    assert f"shared between them; more than 2 of {kept})" in log, log
    # After /ready: the 4-lane kernel compiled once, in a process of its own, in the background;
    # the workers that noticed loaded it, compiling nothing (nor did they compile it before).
    background = log.index("compiling kernel groups quad in the background by process")
    assert log.index("workers ready in") < background, log
    (later_line,) = _LATER.findall(log)
    assert int(later_line[0]) not in workers and int(later_line[1]) > 0, log
    loads = _LOADED.findall(log)
    assert loads and all(int(p) in workers and int(n) > 0 and c == "0" for p, n, c in loads), log
    assert "the cache lacks them" not in log and "in the background failed" not in log, log
    assert json.loads(marker_file.read_text())["later"] == ["quad"]

    not_ready, log = _serve_until_ready(tmp_path, cache, "warm")
    assert "loading compiled kernels" in log and "compiling kernels" not in log, log
    assert all(b["phase"] in ("starting_workers", "loading_kernels") for b in not_ready)
    workers = _workers(log)
    assert len(workers) == 2 and all(c == 0 and n > 0 for n, c in workers.values()), log
    assert log.count("; later groups loaded: quad (4-lane calls on)") == 2, log  # at once
    assert "in the background" not in log, log  # nothing left to compile
    _prestarted(log)

    # A fresh worker on that cache, warmed as the server warms its workers: no request compiles.
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(cache))  # the spawned worker inherits it
    with ProcessPoolExecutor(1, mp_context=mp.get_context("spawn"),
                             initializer=worker.init_worker, initargs=(os.getpid(), True)) as pool:
        after = pool.submit(_requests).result(timeout=600)
    assert after["cache_dir"].startswith(str(cache)), after
    assert after["compiled"] == 0, after["compiled_keys"]
    assert any(".fly_quad(" in k for k in after["loaded_keys"]), after  # its 4-lane call
    assert after["loaded"] > 0, after

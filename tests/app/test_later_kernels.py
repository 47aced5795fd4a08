"""The 4-lane kernel compiled after ``/ready``, once, in the background (issue 15).

Real processes on a real cache folder: a worker warmed on a cache that lacks the later groups
(``app.system.warmup.LATER``) flies no 4-lane calls; a real server on that cache starts the
background compile at once, and stopping it then leaves no process behind and the marker
without them (its next start compiles them again); the compile process
(``app.system.later.compile_later``) lists them in the marker; the worker, at its next job,
loads them in a thread and turns 4-lane calls on without compiling anything; a fresh worker
loads them at its warm-up. (``tests/app/test_cold_start.py``: the same through a first start.)
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import re
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import pytest

from app import worker
from app.system import kernels, later, warmup
from tests.app.servers import Server
from tests.app.test_job_boundary import OLD_PAYLOAD

pytestmark = pytest.mark.slow

_BACKGROUND = re.compile(r"compiling kernel groups quad in the background .*by process (\d+)")


def _warm_without_later() -> dict[str, Any]:
    """In a worker warmed on an empty cache: write the marker (as the server does after its
    compile): the cache is warm, without the later groups."""
    state = kernels.inspect_cache()
    kernels.record_compile(state, 1.0, {"compiled": 1, "full": False})
    return {"folder": str(state.folder), "state": _state()}


def _state() -> dict[str, Any]:
    from engine import MissionSpec  # noqa: F401 (the engine as the worker has it)
    from engine.batch import _QUAD, work_plan

    report = kernels.worker_report(keys=True)
    return {"quad": _QUAD[0], "plan": [k.__name__ for k, _ in work_plan(8, 2)],
            "compiled": report["compiled"], "loaded_keys": report["loaded_keys"],
            "later": later.loaded()}  # fmt: skip


def _job_then_state() -> dict[str, Any]:
    """A job (the worker's poll runs at its start), then the load thread's end; the state."""
    result = worker.run_job("prediction", OLD_PAYLOAD)
    assert "error" not in result, result
    thread = later._W["thread"]
    if thread is not None:
        thread.join(timeout=300)
    return _state()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def _spawned(cache: Path) -> ProcessPoolExecutor:
    return ProcessPoolExecutor(1, mp_context=mp.get_context("spawn"),
                               initializer=worker.init_worker, initargs=(os.getpid(), True))


def test_a_worker_turns_4_lane_calls_on_once_compiled_in_the_background(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    cache = tmp_path / "numba-cache"
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(cache))  # spawned processes inherit it
    with _spawned(cache) as pool:
        first = pool.submit(_warm_without_later).result(timeout=900)
        folder = Path(first["folder"])
        marker_file = kernels.marker_path(folder)
        before = first["state"]
        assert not before["quad"] and "fly_quad" not in before["plan"], before
        again = pool.submit(_job_then_state).result(timeout=600)  # nothing to load yet
        assert not again["quad"] and again["later"] == [], again

        # A server on that cache starts the background compile at once; stopped meanwhile,
        # it leaves no compile process and a marker without the later groups.
        log = tmp_path / "server.log"
        server = Server(tmp_path / "data", env={"NUMBA_CACHE_DIR": str(cache)}, workers=1,
                        log_level="info", log_path=log)  # fmt: skip
        try:
            server.wait_ready()
            deadline = time.monotonic() + 120
            while not (found := _BACKGROUND.search(log.read_text())):
                assert time.monotonic() < deadline, log.read_text()
                time.sleep(0.1)
            compiler = int(found.group(1))
            assert _alive(compiler), log.read_text()
            time.sleep(2.0)  # into its compile
        finally:
            server.stop()
        deadline = time.monotonic() + 10
        while _alive(compiler) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not _alive(compiler), "the background compile outlived the server"
        assert "compiled in the background" not in log.read_text(), log.read_text()
        assert json.loads(marker_file.read_text())["later"] == []
        assert kernels.later_groups(folder) == []

        # The compile process (as the server runs it) compiles them and lists them.
        with ProcessPoolExecutor(1, mp_context=mp.get_context("spawn")) as compiler_pool:
            report = compiler_pool.submit(later.compile_later).result(timeout=600)
        assert report["recorded"] is True, report
        assert [r["group"] for r in report["reports"]] == list(warmup.LATER)
        assert sum(r["compiled"] for r in report["reports"]) > 0, report
        marker = json.loads(marker_file.read_text())
        assert marker["later"] == ["quad"] and marker["compile_s"] == 1.0, marker  # rest kept

        # The worker started before: its next job notices, a thread loads them, no compile.
        after = pool.submit(_job_then_state).result(timeout=600)
        assert after["quad"] and "fly_quad" in after["plan"], after
        assert after["later"] == ["quad"], after
        assert after["compiled"] == again["compiled"], after  # loaded, nothing compiled
        assert any(".fly_quad(" in k for k in after["loaded_keys"]), after

    with _spawned(cache) as pool:  # a fresh worker loads them at its warm-up
        fresh = pool.submit(_state).result(timeout=600)
    assert fresh["quad"] and fresh["later"] == ["quad"] and fresh["compiled"] == 0, fresh
    assert "fly_quad" in fresh["plan"], fresh


def test_a_marker_of_other_sources_lists_no_later_group(tmp_path: Path) -> None:
    state = kernels.CacheState(tmp_path, writable=True, warm=False, estimate_s=1.0)
    assert kernels.later_groups(tmp_path) == [] and not kernels.record_later(tmp_path, ["quad"])
    kernels.record_compile(state, 2.0, {})
    assert kernels.later_groups(tmp_path) == []
    assert kernels.record_later(tmp_path, ["quad"])
    assert kernels.later_groups(tmp_path) == ["quad"]
    body = json.loads(kernels.marker_path(tmp_path).read_text())
    body.pop("later")  # an older marker: none
    kernels.marker_path(tmp_path).write_text(json.dumps(body))
    assert kernels.later_groups(tmp_path) == []
    body["later"], body["identity"] = ["quad"], {**body["identity"], "numba": "0.0"}
    kernels.marker_path(tmp_path).write_text(json.dumps(body))
    assert kernels.later_groups(tmp_path) == []  # other sources: not these kernels
    assert not kernels.record_later(tmp_path, ["quad"])


def test_a_failed_background_compile_is_a_warning_and_lists_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    """The compile process dies (killed here, as an out-of-memory kill would): the server logs
    a warning, the marker lists nothing, nothing is left running."""
    import asyncio
    import logging

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cache"))  # the child's, if it lives
    folder = tmp_path / "folder"
    folder.mkdir()
    kernels.record_compile(kernels.CacheState(folder, True, False, 1.0), 1.0, {})
    pools: list[ProcessPoolExecutor] = []

    def new_pool() -> ProcessPoolExecutor:
        pools.append(ProcessPoolExecutor(1, mp_context=mp.get_context("spawn")))
        return pools[-1]

    async def scenario() -> None:
        background = later.Background(new_pool)
        background.start(folder, time.time())
        while not pools or not pools[0]._processes:
            await asyncio.sleep(0.01)
        (proc,) = pools[0]._processes.values()
        assert background.status == "compiling"
        proc.kill()
        deadline = time.monotonic() + 60
        while background.status == "compiling":
            assert time.monotonic() < deadline
            await asyncio.sleep(0.05)
        assert background.status == "failed"
        await background.stop()
        assert not proc.is_alive()

    with caplog.at_level(logging.INFO, logger="app.executor"):
        asyncio.run(scenario())
    assert "in the background failed" in caplog.text and "no 4-lane calls" in caplog.text
    assert kernels.later_groups(folder) == []

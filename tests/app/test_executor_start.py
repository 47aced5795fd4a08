"""The local executor's start on a cold numba cache keeps its compile processes as workers
(issue 15), in the pool ``serve`` started before its imports (:mod:`app.system.prestart`), and
its other paths still work: more workers than compile processes, a restart, a compile that
fails, a shutdown while compiling.

Real spawned processes on a real, empty ``NUMBA_CACHE_DIR`` (one full compile, ~30-60 s on the
2-core machine, shared by the tests of this module); no request a worker then serves compiles
anything, in a compile process reused as a worker and in one started after the compile alike.
"""

from __future__ import annotations

import asyncio
import json
import logging
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from app.executor import COMPILING, LocalProcessExecutor
from app.system import kernels, prestart, warmup
from tests.app.test_cold_start import _requests

pytestmark = pytest.mark.slow


def _request_job(payload: dict[str, Any]) -> dict[str, Any]:
    """In a worker: requests reaching every kernel, then what this process compiled in all."""
    return _requests()


async def _on_every_worker(executor: LocalProcessExecutor) -> dict[int, dict[str, Any]]:
    """Run :func:`_request_job` until each worker has run it (a job goes to any free worker:
    as many at once as there are workers, again until every pid has answered)."""
    seen: dict[int, dict[str, Any]] = {}
    for _ in range(10):
        runs = [executor.submit(_request_job, {}) for _ in range(executor.capacity)]
        for report in await asyncio.gather(*[r.future for r in runs]):
            seen[report["pid"]] = report
        if len(seen) == executor.capacity:
            return seen
    raise AssertionError(f"only {sorted(seen)} of {executor.capacity} workers ran a job")


@pytest.fixture(scope="module")
def cache(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """One empty numba cache for this module (the first test compiles into it)."""
    root = tmp_path_factory.mktemp("numba-cache")
    before = os.environ.get("NUMBA_CACHE_DIR")
    os.environ["NUMBA_CACHE_DIR"] = str(root)  # read by inspect_cache; the workers inherit it
    yield root
    if before is None:
        del os.environ["NUMBA_CACHE_DIR"]
    else:
        os.environ["NUMBA_CACHE_DIR"] = before


def test_the_compile_processes_become_the_workers(
    cache: Path, caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.INFO, logger="app.executor")
    workers = warmup.compile_processes() + 1  # one more worker than compile processes
    n = warmup.compile_processes(min(len(warmup.GROUPS), workers))

    async def main() -> None:
        prestart.prestart(workers)  # as serve does before its imports
        assert prestart._pool is not None
        early = prestart._pool[1]
        await asyncio.sleep(0.5)  # the workers are importing meanwhile
        spawned = set(early._processes)  # type: ignore[attr-defined]
        executor = LocalProcessExecutor(workers)
        try:
            await executor.start()
            assert executor.ready and executor._pool is early and prestart._pool is None
            groups = [r for r in caplog.records if r.getMessage().startswith("kernel group ")]
            compilers = {int(r.getMessage().split(" by process ")[1].split()[0]) for r in groups}
            # n at once; the group given to the first one done may go to an idle worker instead
            assert len(groups) == len(warmup.GROUPS) and len(compilers) >= n, caplog.text
            assert f"compiling kernels in {n} processes" in caplog.text
            for r in groups:  # the first groups by the workers' first task (prestart.early)
                first = any(f" group {g} " in r.getMessage() for g in list(warmup.GROUPS)[:n])
                assert r.getMessage().endswith("(the worker's first task)") == first, caplog.text
            pids = set(executor.worker_pids())
            assert len(pids) == workers and compilers <= pids, (compilers, pids)  # all kept
            assert pids == spawned  # the workers prestart had started
            started = {r["pid"]: r for r in executor.reports}
            assert set(started) == pids
            for pid, r in started.items():  # each loaded what it did not compile
                assert (r["compiled"] > 0) == (pid in compilers), r
                assert r["loaded"] > 0 or n == 1, r  # one compile process compiled them all
                assert r["times"]["warm"] is not None, r
            marker = json.loads(next(cache.glob(f"*/{kernels.MARKER}-*.json")).read_text())
            assert marker["full"] is True and marker["processes"] == len(compilers), marker
            assert "compiled kernel signatures itself" not in caplog.text

            after = await _on_every_worker(executor)  # no request compiles anything
            assert set(after) == pids
            for pid, r in after.items():
                assert r["compiled"] == started[pid]["compiled"], r["compiled_keys"]

            generation = executor.generation  # a restart: a fresh pool that loads them all
            assert await executor.restart(generation)
            fresh = set(executor.worker_pids())
            assert executor.ready and len(fresh) == workers and not fresh & pids
            assert all(r["compiled"] == 0 and r["loaded"] > 0 for r in executor.reports)
        finally:
            await executor.shutdown()
        assert not set(executor.worker_pids())

    asyncio.run(main())


def test_a_failed_compile_leaves_each_worker_to_warm_itself(
    cache: Path, caplog: pytest.LogCaptureFixture, monkeypatch: pytest.MonkeyPatch
) -> None:
    # The cache holds the kernels but no marker (cold); the first group fails in the compile
    # process (a name its GROUPS lacks: KeyError there), the others are still loading.
    caplog.set_level(logging.INFO, logger="app.executor")
    for marker in cache.glob(f"*/{kernels.MARKER}-*.json"):
        marker.unlink()
    monkeypatch.setattr(warmup, "GROUPS", {"no_such_group": lambda: None, **warmup.GROUPS})

    async def main() -> None:
        executor = LocalProcessExecutor(2)
        try:
            await executor.start()
            assert executor.ready
            assert "compiling the kernels in the warm-up processes failed" in caplog.text
            assert "KeyError: 'no_such_group'" in caplog.text
            pids = set(executor.worker_pids())
            assert {r["pid"] for r in executor.reports} == pids and len(pids) == 2
            for r in executor.reports:  # fresh workers warmed by their initializer
                assert r["compiled"] == 0 and r["loaded"] > 0, r
        finally:
            await executor.shutdown()

    asyncio.run(main())
    assert not list(cache.glob(f"*/{kernels.MARKER}-*.json"))  # no marker for a failed compile


def test_a_shutdown_while_compiling_ends_the_compile_processes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "empty"))

    async def main() -> None:
        executor = LocalProcessExecutor(2)
        starting = asyncio.create_task(executor.start())
        for _ in range(600):
            await asyncio.sleep(0.05)
            warming = executor._warming
            procs = list((getattr(warming, "_processes", None) or {}).values())
            if executor.phase == COMPILING and len(procs) == warmup.compile_processes(2):
                break
        else:
            raise AssertionError("the compile processes did not start")
        starting.cancel()  # as the server's lifespan does at shutdown
        with pytest.raises(asyncio.CancelledError):
            await starting
        await executor.shutdown()
        assert not executor.ready and executor._warming is None
        for proc in procs:
            proc.join(timeout=10)
            assert not proc.is_alive()

    asyncio.run(main())

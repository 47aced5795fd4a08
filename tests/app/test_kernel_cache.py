"""The server's view of the numba cache (app.system.kernels): writable, cold or warm, estimate."""

from __future__ import annotations

import json
import multiprocessing as mp
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import pytest

from app.system import kernels, warmup


@pytest.fixture
def cache_root(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    root = tmp_path / "numba"
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(root))
    return root


def test_an_empty_cache_is_cold_until_a_warm_up_is_recorded(cache_root: Path) -> None:
    state = kernels.inspect_cache()
    assert state.folder.parent == cache_root and state.folder.is_dir()
    assert state.writable and not state.warm
    assert state.estimate_s == kernels.DEFAULT_COMPILE_S

    kernels.record_compile(state, 12.34, {"compiled": 7})
    again = kernels.inspect_cache()
    assert again.warm and again.writable
    marker = json.loads(kernels.marker_path(state.folder).read_text())
    assert marker["compile_s"] == 12.3 and marker["compiled"] == 7


def test_a_marker_for_other_source_stamps_is_cold(cache_root: Path) -> None:
    # Numba recompiles a kernel whose source file's mtime or size changed (a fresh clone).
    state = kernels.inspect_cache()
    kernels.record_compile(state, 30.0, {"compiled": 1})
    path = kernels.marker_path(state.folder)
    marker = json.loads(path.read_text())
    first = next(iter(marker["identity"]["sources"]))
    marker["identity"]["sources"][first][0] -= 1.0
    path.write_text(json.dumps(marker))
    assert not kernels.inspect_cache().warm


def test_the_estimate_is_the_last_full_compile_measured_beside(cache_root: Path) -> None:
    older = cache_root / "0123456789abcdef"  # an earlier engine version's folder
    older.mkdir(parents=True)
    (older / f"{kernels.MARKER}-0a1b2c.json").write_text(json.dumps({"compile_s": 41.5,
                                                                     "full": True}))
    state = kernels.inspect_cache()
    assert not state.warm and state.estimate_s == 41.5


def test_a_warm_up_that_mostly_loaded_is_no_estimate(cache_root: Path) -> None:
    # The defect: "about 1 s" on a clean clone that then compiled for 36 s, because the newest
    # marker beside came from a warm-up that had loaded most kernels from the cache.
    full = cache_root / "0123456789abcdef"
    full.mkdir(parents=True)
    (full / f"{kernels.MARKER}-0a1b2c.json").write_text(json.dumps({"compile_s": 36.2,
                                                                    "full": True}))
    state = kernels.inspect_cache()
    kernels.record_compile(state, 1.04, {"compiled": 2, "loaded": 3, "shared": 0, "full": False,
                                         "processes": 1})  # fmt: skip
    marker = json.loads(kernels.marker_path(state.folder).read_text())
    assert marker["full"] is False and marker["compiled"] == 2 and marker["loaded"] == 3
    assert kernels.inspect_cache().estimate_s == 36.2  # the newer partial one is skipped
    (full / f"{kernels.MARKER}-0a1b2c.json").write_text(json.dumps({"compile_s": 36.2}))
    assert kernels.inspect_cache().estimate_s == kernels.DEFAULT_COMPILE_S  # not known: full


def test_a_real_partial_warm_up_writes_a_partial_marker(cache_root: Path) -> None:
    # Real processes on a real cache folder: one compiles the open-loop kernels (as a replay
    # run by hand would), then a warm-up as the server runs it loads them from the cache.
    state = kernels.inspect_cache()
    ctx = mp.get_context("spawn")
    with ProcessPoolExecutor(1, mp_context=ctx) as pool:
        first = pool.submit(warmup.warm_group, "open_loop").result(timeout=300)
    assert first["compiled"] > 0 and first["loaded"] == 0, first
    with ProcessPoolExecutor(1, mp_context=ctx) as pool:
        reports = [f.result(timeout=300) for f in warmup.compile_groups(pool, ["open_loop"])]
    total = warmup.summarize(reports)
    assert total["loaded"] > 0 and total["compiled"] == 0 and total["full"] is False, total
    kernels.record_compile(state, reports[0]["seconds"], total)
    marker = json.loads(kernels.marker_path(state.folder).read_text())
    assert marker["full"] is False and marker["loaded"] == total["loaded"], marker
    assert kernels.inspect_cache().estimate_s == kernels.DEFAULT_COMPILE_S
    # The first process's compile, as the marker a full warm-up writes, is an estimate.
    kernels.record_compile(state, first["seconds"], warmup.summarize([first]))
    assert kernels.inspect_cache().estimate_s == round(first["seconds"], 1)


def test_the_totals_tell_loads_from_before_from_loads_between_warm_up_processes() -> None:
    a = {"pid": 1, "compiled": 2, "compiled_keys": ["f(int64,)", "g(int64,)"], "loaded_keys": []}
    b = {"pid": 2, "compiled": 1, "compiled_keys": ["h(int64,)"],
         "loaded_keys": ["g(int64,)", "k(int64,)"]}  # fmt: skip
    assert warmup.summarize([a, b]) == {"compiled": 3, "loaded": 1, "shared": 1, "full": False,
                                        "processes": 2}  # fmt: skip
    b["loaded_keys"] = ["g(int64,)"]
    assert warmup.summarize([a, b])["full"] is True


def test_a_cache_that_cannot_be_written_says_why(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(blocker))
    state = kernels.inspect_cache()
    assert not state.writable and not state.warm and state.reason

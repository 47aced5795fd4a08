"""The benchmark commands that issue 15 names print what it asks for, run as a user runs them.

``bench_montecarlo.py --json`` and ``bench_service.py --json`` are where the docs' figures come
from, but they are not tests (no timed assertions here): nothing ran them whole, and the
Monte-Carlo one broke unseen for a day (its service run unpacked an older ``_start``). Here each
runs in a process of its own, small (2 runs, 1 repeat), against a real server, and its JSON is
checked for the figures' names and for plausible values. Nothing here compares a time with a
target: machines are noisy (docs/benchmarks.md).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

pytestmark = pytest.mark.slow

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent


def _run_json(tmp: Path, script: str, *args: str, timeout_s: float = 600.0) -> dict[str, Any]:
    """Run ``tests/benchmarks/SCRIPT ARGS`` from the repository root; its last stdout line,
    parsed (the scripts print one JSON object with ``--json``).

    Its output goes to files, not pipes: a server the script failed to stop would hold a pipe
    open, and the test would wait for it rather than report the script's error."""
    out, err = tmp / "stdout", tmp / "stderr"
    with out.open("w") as stdout, err.open("w") as stderr:
        done = subprocess.run([sys.executable, str(HERE / script), *args], cwd=ROOT,
                              stdout=stdout, stderr=stderr, timeout=timeout_s)  # fmt: skip
    assert done.returncode == 0, err.read_text()[-3000:]
    figures: dict[str, Any] = json.loads(out.read_text().strip().splitlines()[-1])
    return figures


def _positive(figures: dict[str, Any], *names: str) -> None:
    for name in names:
        value = figures[name]
        assert isinstance(value, float) and math.isfinite(value) and value > 0.0, (name, value)


def test_bench_montecarlo_json_gives_the_issue_figures(tmp_path: Path) -> None:
    figures = _run_json(tmp_path, "bench_montecarlo.py", "--runs", "2", "--json")
    _positive(figures, "mc100_dt1ms_s", "mc100_fast_s", "ns_per_run_step", "peak_rss_10ms_mib")
    assert figures["runs"] == 2 and figures["threads"] == 2
    assert figures["load_average"] >= 0.0
    # 2 runs of the long survey at 1 ms are ~2.3 million run-steps.
    assert 2.0e6 < figures["engine_1ms"]["run_steps"] < 2.6e6
    # The same runs through a real server: submitted, flown by its workers, results read back.
    service = figures["service"]["0.01"]
    assert service["wall_s"] > service["engine_s"] > 0.0
    assert service["chunks"] >= 1
    # The engine and the service fly the same runs: the engine's mean energy is the
    # long survey's (~540 kJ, docs/benchmarks.md).
    assert 4.5e5 < figures["engine_10ms"]["energy_mean_j"] < 6.5e5


def test_bench_service_json_gives_the_start_times(tmp_path: Path) -> None:
    figures = _run_json(tmp_path, "bench_service.py", "--json", "--repeats", "1", "--jobs", "2")
    _positive(figures, "cold_start_ready_s", "warm_start_ready_s", "engine_s", "http_s",
              "jobs_per_s", "cancel_to_next_s")  # fmt: skip
    # The cold start compiled into an empty cache, the warm one loaded what it wrote.
    assert figures["cold_start_cpu_s"] > figures["warm_start_cpu_s"]
    assert figures["http_s"] > figures["engine_s"]
    assert figures["cpus"] >= 1 and len(figures["load_average"]) == 3


def test_targets_counts_the_rounds_that_met_each_target() -> None:
    import targets  # tests/benchmarks/targets.py: this folder is on sys.path under pytest

    good = {"load_before": 0.5, "load_after": 0.7, "mc100_dt1ms_s": 9.1, "mc100_fast_s": 1.2,
            "long_mission_s": 0.55, "fast_mission_s": 0.067, "cold_start_ready_s": 20.0,
            "warm_start_ready_s": 3.0, "energy_j": targets.ENERGY_J}  # fmt: skip
    slow = {**good, "fast_mission_s": 0.0701, "mc100_dt1ms_s": 10.0}
    summary = targets.summarise([good, slow])
    met = {t["key"]: t["met"] for t in summary["targets"]}
    assert met == {"mc100_dt1ms_s": 2, "mc100_fast_s": 2, "long_mission_s": 2, "fast_mission_s": 1,
                   "cold_start_ready_s": 2, "warm_start_ready_s": 2}  # fmt: skip
    assert summary["energy_unchanged_9_digits"]
    moved = {**good, "energy_j": targets.ENERGY_J * (1 + 2e-9)}
    assert not targets.summarise([good, moved])["energy_unchanged_9_digits"]

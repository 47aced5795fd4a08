"""The benchmark commands that issue 15 names print what it asks for, run as a user runs them.

``bench_montecarlo.py --json`` and ``bench_service.py --json`` are where the docs' figures come
from, but they are not tests (no timed assertions here): nothing ran them whole, and the
Monte-Carlo one broke unseen for a day (its service run unpacked an older ``_start``). Here each
runs in a process of its own, small (2 runs, 1 repeat), against a real server, and its JSON is
checked for the figures' names and for plausible values. Nothing here compares a time with a
target: machines are noisy (docs/benchmarks.md).
"""

from __future__ import annotations

import math
from typing import Any

import pytest
import targets  # tests/benchmarks/targets.py: pytest puts this folder on sys.path

pytestmark = pytest.mark.slow


def _positive(figures: dict[str, Any], *names: str) -> None:
    for name in names:
        value = figures[name]
        assert isinstance(value, float) and math.isfinite(value) and value > 0.0, (name, value)


def test_bench_montecarlo_json_gives_the_issue_figures() -> None:
    figures = targets.run_json("bench_montecarlo.py", "--runs", "2", "--json")
    _positive(figures, "mc100_dt1ms_s", "mc100_fast_s", "ns_per_run_step", "peak_rss_10ms_mib")
    assert figures["runs"] == 2 and figures["threads"] == 2
    assert figures["load_average"] >= 0.0
    # 2 runs of the long survey at 1 ms are ~2.3 million run-steps.
    assert 2.0e6 < figures["engine_1ms"]["run_steps"] < 2.6e6
    # The same runs through a real server: submitted, flown by its workers, results read back.
    service = figures["service"]["0.01"]
    # (engine_s sums the chunks' engine time over the workers: it may exceed the wall time.)
    assert service["wall_s"] > 0.0 and service["engine_s"] > 0.0 and service["chunks"] >= 1
    # The runs flown are the long survey's: ~540 kJ each (docs/benchmarks.md).
    assert 4.5e5 < figures["engine_10ms"]["energy_mean_j"] < 6.5e5


def test_bench_service_json_gives_the_start_times() -> None:
    figures = targets.run_json("bench_service.py", "--json", "--repeats", "1", "--jobs", "2")
    _positive(figures, "cold_start_ready_s", "warm_start_ready_s", "engine_s", "http_s",
              "jobs_per_s", "cancel_to_next_s")  # fmt: skip
    # The cold start compiled into an empty cache, the warm one loaded what it wrote.
    assert figures["cold_start_cpu_s"] > figures["warm_start_cpu_s"]
    assert figures["http_s"] > figures["engine_s"]
    assert figures["cpus"] >= 1 and len(figures["load_average"]) == 3


def test_targets_counts_the_rounds_that_met_each_target() -> None:
    good = {"load_before": 0.5, "load_after": 0.7, "mc100_dt1ms_s": 9.1, "mc100_fast_s": 1.2,
            "long_mission_s": 0.55, "fast_mission_s": 0.067, "cold_start_ready_s": 20.0,
            "warm_start_ready_s": 3.0, "energy_j": targets.ENERGY_J,
            "probe_before": {"clock_ghz": 3.2}, "probe_after": {"clock_ghz": 3.1}}  # fmt: skip
    slow = {**good, "fast_mission_s": 0.0701, "mc100_dt1ms_s": 10.0,
            "probe_before": {"clock_ghz": 2.6}}  # fmt: skip
    summary = targets.summarise([good, slow])
    assert summary["clock_ghz"] == [(3.2, 3.1), (2.6, 3.1)]
    assert summary["all_met"] == 1
    met = {t["key"]: t["met"] for t in summary["targets"]}
    assert met == {"mc100_dt1ms_s": 2, "mc100_fast_s": 2, "long_mission_s": 2, "fast_mission_s": 1,
                   "cold_start_ready_s": 2, "warm_start_ready_s": 2}  # fmt: skip
    assert summary["energy_unchanged_9_digits"]
    moved = {**good, "energy_j": targets.ENERGY_J * (1 + 2e-9)}
    assert not targets.summarise([good, moved])["energy_unchanged_9_digits"]


def test_probe_times_its_fixed_loops() -> None:
    figures = targets.run_json("probe.py", "--json", "--repeats", "1")
    _positive(figures, "chain_ns", "clock_ghz", "spread_ns")
    # A dependent fma is 4 cycles: 0.5-5 GHz is any CPU this runs on; the eight chains overlap.
    assert 0.5 < figures["clock_ghz"] < 5.0
    assert figures["spread_ns"] < figures["chain_ns"]

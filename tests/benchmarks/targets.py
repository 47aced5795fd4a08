"""Issue 15's targets, each checked by its benchmark, in rounds: one command for all of them.

Each round runs, one after another in processes of their own (nothing else should run):

* ``bench_engine.py --json --repeat 5``: one long survey on one core, best wall of 5, at
  dt = 1 ms (target 0.6 s) and at the fast step (0.07 s), and its energy (unchanged to 9
  digits: :data:`ENERGY_J`);
* ``bench_montecarlo.py --json --skip-service``: 100 disturbed long surveys on 2 threads, wall,
  at 1 ms (10 s) and at the fast step (1.5 s);
* ``bench_service.py --json --start-only``: ``serve`` to ``/ready`` 200 with 2 workers on an
  empty numba cache (30 s), then on the cache it filled (5 s);

and ``probe.py --json`` before and after them: the core's speed on a loop that never changes
(its clock estimate, ``clock_ghz``), so that a round slower than the others shows whether the
machine or the code was slower.

It prints a table (or ``--json``): every figure of every round against its target, how many
rounds met it and how many met all six, and the load averages and the probe's clock around each
round. Run ``python
tests/benchmarks/targets.py [--rounds 3] [--json]``. A fresh clone's first ``serve``, with no
``__pycache__`` either, is ``tests/benchmarks/fresh_serve.sh``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent

#: (figure, the command's key, target: at most, unit), in the issue's order.
TARGETS = (
    ("100 runs at 1 ms, 2 threads", "mc100_dt1ms_s", 10.0, "s"),
    ("100 runs at the fast step", "mc100_fast_s", 1.5, "s"),
    ("one long survey at 1 ms", "long_mission_s", 0.6, "s"),
    ("one long survey, fast step", "fast_mission_s", 0.07, "s"),
    ("serve to /ready, empty cache", "cold_start_ready_s", 30.0, "s"),
    ("serve to /ready, cached", "warm_start_ready_s", 5.0, "s"),
)
#: The long survey's energy at dt = 1 ms (J) since the energy model of Session 18
#: (docs/performance.md: ``ab_bits.py --full``); the issue asks for it unchanged to 9 digits.
ENERGY_J = 537063.0761808676

COMMANDS = (
    ("bench_engine.py", "--json", "--repeat", "5"),
    ("bench_montecarlo.py", "--json", "--skip-service"),
    ("bench_service.py", "--json", "--start-only"),
)


def run_json(script: str, *args: str, timeout_s: float = 900.0) -> dict[str, Any]:
    """Run ``tests/benchmarks/SCRIPT ARGS`` from the repository root and return its JSON (the
    last line it prints); :class:`RuntimeError` with the end of its stderr if it fails.

    Its output goes to files, not pipes: a server the script failed to stop would hold a pipe
    open, and the caller would wait for that server rather than see the script's error."""
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        done = subprocess.run([sys.executable, str(HERE / script), *args], cwd=ROOT,
                              stdout=out, stderr=err, timeout=timeout_s)  # fmt: skip
        out.seek(0), err.seek(0)
        if done.returncode != 0:
            raise RuntimeError(f"{script} exited with {done.returncode}:\n{err.read()[-3000:]}")
        figures: dict[str, Any] = json.loads(out.read().strip().splitlines()[-1])
    return figures


def one_round() -> dict[str, Any]:
    """Every command once; their figures merged, with the load average before and after."""
    figures: dict[str, Any] = {"load_before": round(os.getloadavg()[0], 2)}
    figures["probe_before"] = run_json("probe.py", "--json")
    for script, *args in COMMANDS:
        figures.update(run_json(script, *args))
    figures["probe_after"] = run_json("probe.py", "--json")
    figures["load_after"] = round(os.getloadavg()[0], 2)
    return figures


def summarise(rounds: list[dict[str, Any]]) -> dict[str, Any]:
    """Each target's values over the rounds and how many met it, how many rounds met them all;
    the energy check."""
    loads = [(r["load_before"], r["load_after"]) for r in rounds]
    clocks = [(r["probe_before"]["clock_ghz"], r["probe_after"]["clock_ghz"]) for r in rounds]
    out: dict[str, Any] = {"targets": [], "rounds": len(rounds), "load": loads,
                           "clock_ghz": clocks}  # fmt: skip
    for label, key, limit, unit in TARGETS:
        values = [float(r[key]) for r in rounds]
        met = sum(v <= limit for v in values)
        out["targets"].append({"figure": label, "key": key, "target": limit, "unit": unit,
                               "values": values, "met": met})  # fmt: skip
    out["all_met"] = sum(all(float(r[key]) <= limit for _, key, limit, _ in TARGETS)
                         for r in rounds)  # fmt: skip
    energies = [float(r["energy_j"]) for r in rounds]
    out["energy_j"] = energies
    out["energy_unchanged_9_digits"] = all(f"{e:.9g}" == f"{ENERGY_J:.9g}" for e in energies)
    return out


def _print(summary: dict[str, Any]) -> None:
    n = summary["rounds"]
    loads = ", ".join(f"{a:.2f}->{b:.2f}" for a, b in summary["load"])
    clocks = ", ".join(f"{a:.2f}->{b:.2f}" for a, b in summary["clock_ghz"])
    print(f"issue 15 targets, {n} round(s), load average per round {loads}")
    print(f"  the core's clock by probe.py (GHz, an estimate) per round {clocks}")
    for t in summary["targets"]:
        values = ", ".join(f"{v:.4g}" for v in t["values"])
        print(f"  {t['figure']:30s} <= {t['target']:g} {t['unit']}: {values}"
              f"  (met {t['met']}/{n})")  # fmt: skip
    print(f"  rounds that met all six: {summary['all_met']}/{n}")
    same = "yes" if summary["energy_unchanged_9_digits"] else "NO"
    print(f"  long survey energy {ENERGY_J:.9g} J to 9 digits: {same}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    rounds = [one_round() for _ in range(args.rounds)]
    summary = summarise(rounds)
    if args.json:
        print(json.dumps({**summary, "figures": rounds}))
    else:
        _print(summary)


if __name__ == "__main__":
    main()

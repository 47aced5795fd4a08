"""Bit-for-bit check between two checkouts: hashes of the kernel's outputs.

Run it once per checkout, with that checkout's engine first on the path, from a folder without
an ``engine`` of its own, and compare the two JSON lines::

    git archive main engine | tar -x -C /tmp/mcA
    cd /tmp && PYTHONPATH=/tmp/mcA /path/to/checkout/.venv/bin/python \\
        /path/to/checkout/tests/benchmarks/ab_bits.py [--full]
    cd /tmp && PYTHONPATH=/path/to/checkout /path/to/checkout/.venv/bin/python \\
        /path/to/checkout/tests/benchmarks/ab_bits.py [--full]

Hashes every output row and summary of ``fly_block`` on the 16 disturbed runs of
``bench_kernel_phases.py`` (the first 120 s of flight, dt = 1 ms and 10 ms), and prints the
long survey flown alone at the fast step, its energy and a hash of its output series
(``--full``: also at dt = 1 ms, ~1 s more).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

import numpy as np

import engine
from engine.api import FAST_OPTIONS, SimOptions, simulate
from engine.core.loop import fly_block
from engine.presets import M690A
from engine.reference import LONG_SURVEY

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_kernel_phases import block_inputs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--full", action="store_true")
    a = parser.parse_args()
    res: dict[str, str] = {"engine": str(Path(engine.__file__).parent)}
    for dt in (0.001, 0.01):
        args, _ = block_inputs(dt, 120.0)
        fly_block(*args)
        o = args[2]
        data = np.nan_to_num(o.out, nan=-7.0).tobytes() + o.summary.tobytes()
        res[f"block_{dt}_sha256"] = hashlib.sha256(data).hexdigest()[:16]
    for name, options in (("fast", FAST_OPTIONS), ("1ms", SimOptions())):
        if name == "1ms" and not a.full:
            continue
        run = simulate(LONG_SURVEY.mission, M690A, LONG_SURVEY.wind, options)
        res[f"single_{name}_energy_j"] = repr(run.energy_j)
        series = np.ascontiguousarray(run.series).tobytes()  # every output row of the flight
        res[f"single_{name}_series_sha256"] = hashlib.sha256(series).hexdigest()[:16]
    print(json.dumps(res))


if __name__ == "__main__":
    main()

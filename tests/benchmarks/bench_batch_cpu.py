"""CPU time of one thread flying a 32-run batch of the long survey at the fast step: 32 mean
winds from 3 to 9 m/s, all the turbulence drawn (no first horizon, as a sweep flies).

Prints one JSON line: best CPU times of three calls, the summed energy (the same on both sides
of an A/B) and the load average. For an A/B, run it alternately with each engine first on the
path, from a folder without an ``engine`` of its own::

    cd /tmp && PYTHONPATH=/tmp/A python /path/to/tests/benchmarks/bench_batch_cpu.py
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import replace

import numpy as np

import engine
from engine import FAST_OPTIONS, M690A
from engine.batch import simulate_batch
from engine.reference import LONG_SURVEY


def main() -> None:
    winds = [replace(LONG_SURVEY.wind, speed_m_s=float(s)) for s in np.linspace(3, 9, 32)]
    simulate_batch(LONG_SURVEY.mission, [M690A] * 16, winds[:16], FAST_OPTIONS, threads=1)
    times, batch = [], None
    for _ in range(3):
        t0 = time.process_time()
        batch = simulate_batch(LONG_SURVEY.mission, [M690A] * 32, winds, FAST_OPTIONS, threads=1)
        times.append(time.process_time() - t0)
    assert batch is not None
    print(json.dumps({"engine": engine.__file__, "cpu_s": [round(t, 3) for t in times],
                      "energy_sum_j": float(batch.energy_j.sum()),
                      "load_average": os.getloadavg()[0]}))  # fmt: skip


if __name__ == "__main__":
    main()

"""Do the single run's derivative evaluations overlap? (docs/performance.md 2g)

Times ``engine.core.profile.rk4_chain`` (four scalar derivative evaluations and the RK4 sums
per step, one lane of the long survey's first disturbed run at its start, the commands held)
in three modes: each step chained to the last (as the kernel), steps independent, and every
evaluation independent. CPU ns per step, best of ``--repeat``::

    .venv/bin/python tests/benchmarks/bench_rk4_chain.py [--steps 200000] [--repeat 5]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from engine.core import layout as L
from engine.core.profile import CHAIN_NONE, CHAIN_STAGES, CHAIN_STEPS, rk4_chain

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_kernel_phases import block_inputs

MODES = {"steps_chained": CHAIN_STEPS, "stages_chained": CHAIN_STAGES, "independent": CHAIN_NONE}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=200_000)
    parser.add_argument("--repeat", type=int, default=5)
    a = parser.parse_args()
    runs = block_inputs(0.001, 5.0)[0][0]
    s0, vp = runs.state0[0].copy(), runs.vp[0].copy()
    cmd = np.zeros(7)
    cmd[:4] = s0[L.S_OMEGA : L.S_OMEGA + 4]
    cmd[4:] = (3.0, 2.0, 0.0)  # some wind (m/s), so that the airspeed terms are not zero
    best = dict.fromkeys(MODES, float("inf"))
    for mode in MODES.values():
        rk4_chain(s0, vp, cmd, 10, 0.001, mode)  # compile or load
    for _ in range(a.repeat):  # the modes alternately, so that they see the same load
        for name, mode in MODES.items():
            c0 = time.process_time()
            rk4_chain(s0, vp, cmd, a.steps, 0.001, mode)
            best[name] = min(best[name], time.process_time() - c0)
    out: dict[str, object] = {f"{k}_ns_per_step": round(v / a.steps * 1e9, 1)
                              for k, v in best.items()}  # fmt: skip
    out["load_average"] = os.getloadavg()[0]
    print(json.dumps(out))


if __name__ == "__main__":
    main()

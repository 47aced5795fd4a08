"""Where a cold compile's time goes: the warm-up groups compiled one after another in this
process, user and system CPU seconds of each (docs/performance.md §6).

Run it into an empty cache, one process per measurement (the second run would load)::

    NUMBA_CACHE_DIR=$(mktemp -d) .venv/bin/python tests/benchmarks/compile_groups.py \\
        [--groups block,single,open_loop] [--passes] [--plain]

``--passes``: also numba's time per compiler pass, nested compiles (a callee's, inside its
caller's type inference) subtracted, summed over every function compiled. ``--plain``: compile
as numba does, without ``engine._jit``'s roomy frame (``ROOMY_COMPILE = False``), for an A/B.
The system calls behind the system time: ``strace -f -c -o FILE`` before the same command;
a sampling profile: ``py-spy record -r 200 -f raw -o FILE --`` before it.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import time
from typing import Any

import engine._jit
from app.system import warmup


def _pass_timer() -> dict[str, float]:
    """Time numba's compiler passes, exclusive of the compiles nested in them."""
    from numba.core import compiler_machinery

    seconds: dict[str, float] = collections.defaultdict(float)
    stack: list[float] = []
    run_pass = compiler_machinery.PassManager._runPass

    def timed(self: Any, index: int, pss: Any, state: Any) -> Any:
        t0 = time.perf_counter()
        stack.append(0.0)
        try:
            return run_pass(self, index, pss, state)
        finally:
            took, nested = time.perf_counter() - t0, stack.pop()
            seconds[pss.name()] += took - nested
            if stack:
                stack[-1] += took

    compiler_machinery.PassManager._runPass = timed  # type: ignore[method-assign]
    return seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--groups", default=",".join(warmup.GROUPS))
    parser.add_argument("--passes", action="store_true")
    parser.add_argument("--plain", action="store_true")
    a = parser.parse_args()
    engine._jit.ROOMY_COMPILE = not a.plain
    seconds = _pass_timer() if a.passes else None
    out: dict[str, Any] = {"roomy": not a.plain, "load_average": os.getloadavg()[0]}
    for name in a.groups.split(","):
        before = os.times()
        report = warmup.warm_group(name)
        after = os.times()
        out[name] = {"user_s": round(after.user - before.user, 2),
                     "system_s": round(after.system - before.system, 2),
                     "compiled": report["compiled"], "loaded": report["loaded"]}  # fmt: skip
    if seconds is not None:
        top = sorted(seconds.items(), key=lambda kv: -kv[1])[:12]
        out["passes_s"] = {k: round(v, 2) for k, v in top}
    print(json.dumps(out))


if __name__ == "__main__":
    main()

"""A kernel's callees are internal functions of its compiled library (``engine._jit``).

Numba links every callee into the calling kernel's library as a weak (``linkonce_odr``)
function; ``engine._jit`` makes those copies internal before LLVM optimises the library, so that
LLVM may drop the array-argument words a callee never reads and call it directly, in registers,
rather than through the PLT. Each case compiles ``loop._wind_lanes`` (which calls
``loop._wind_fill`` with three arrays) in a fresh process and a fresh cache (machine code loaded
from a cache has no assembly to inspect), once as the engine does and once with the setting
off: the results must agree bit for bit and only the engine's call may go through the PLT.
"""

from __future__ import annotations

from typing import Any

import pytest

from tests.engine.helpers import fresh_compile_on_off

SCRIPT = """
import hashlib, json, sys
import numpy as np
import engine._jit
engine._jit.INTERNAL_CALLEES = sys.argv[1] == "1"
from engine.core.loop import _wind_lanes
rng = np.random.default_rng(7)
mean, turb = rng.normal(size=(3, 3)), rng.normal(size=(3, 50, 3))
wm, tb = _wind_lanes(mean, turb, np.array([2, 0, 1, 1]), 4)
asm = next(iter(_wind_lanes.inspect_asm().values()))
calls = [line for line in asm.splitlines() if "call" in line and "_wind_fill" in line]
print(json.dumps({"plt_calls": sum("@PLT" in line for line in calls),
                  "push": asm.count("push"),
                  "bits": hashlib.sha256(wm.tobytes() + tb.tobytes()).hexdigest()}))
"""


@pytest.fixture(scope="module")
def compiled(tmp_path_factory: pytest.TempPathFactory) -> dict[bool, dict[str, Any]]:
    folder = tmp_path_factory.mktemp("linkage")
    return fresh_compile_on_off(SCRIPT, folder)


def test_callees_are_called_directly_and_give_the_same_bits(
    compiled: dict[bool, dict[str, Any]],
) -> None:
    internal, weak = compiled[True], compiled[False]
    assert weak["plt_calls"] > 0  # numba's own linkage: the weak copy, through the PLT
    assert internal["plt_calls"] == 0  # called directly, or inlined
    assert internal["push"] < weak["push"]  # fewer argument words on the stack
    assert internal["bits"] == weak["bits"]

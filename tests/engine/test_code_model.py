"""The kernels are compiled in LLVM's small code model on x86-64 (``engine._jit``).

Numba's own JIT setting there (the large code model) loads every floating-point constant's
address with a ``movabsq`` before using it; ``engine._jit`` compiles position-independent code
in the small model instead, where a constant is a RIP-relative operand. Each case compiles a
small kernel with constants (``rotor.motor_efficiency``) in a fresh process and a fresh cache
(machine code loaded from a cache has no assembly to inspect), once as the engine does and once
with numba's CPU target made before the engine is imported (the setting then cannot apply): the
results must agree bit for bit and only the engine's machine code may be free of ``movabsq``.
"""

from __future__ import annotations

import platform
from typing import Any

import pytest

from tests.engine.helpers import fresh_compile_on_off

pytestmark = pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"),
                                reason="numba's large JIT code model is x86-64's")  # fmt: skip

SCRIPT = """
import json, sys, warnings
import numba
from numba.core.registry import cpu_target
if sys.argv[1] == "0":  # numba's CPU target made first: engine._jit comes too late for it
    cpu_target.target_context
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    import engine._jit
from engine.core.rotor import motor_efficiency
args = (314.0, 0.3, 2e-4, -3e-8, 1e-12, -2e-16, 1e-20, 0.05)
value = motor_efficiency(*args)
asm = next(iter(motor_efficiency.inspect_asm().values()))
print(json.dumps({"movabs": asm.count("movabs"), "rip": asm.count("(%rip)"),
                  "value": value.hex(),
                  "lmm": bool(numba.config.USE_LLVMLITE_MEMORY_MANAGER),
                  "warned": any("large code model" in str(w.message) for w in caught)}))
"""


@pytest.fixture(scope="module")
def compiled(tmp_path_factory: pytest.TempPathFactory) -> dict[bool, dict[str, Any]]:
    folder = tmp_path_factory.mktemp("code_model")
    return fresh_compile_on_off(SCRIPT, folder)


def test_constants_are_rip_relative_in_the_small_code_model(
    compiled: dict[bool, dict[str, Any]],
) -> None:
    small = compiled[True]
    assert small["movabs"] == 0
    assert small["rip"] > 0  # the constants, as operands
    assert small["lmm"]  # llvmlite's memory manager: an object's sections in one block
    assert not small["warned"]


def test_numba_s_own_code_model_loads_constant_addresses(
    compiled: dict[bool, dict[str, Any]],
) -> None:
    """Numba's CPU target made before ``engine._jit`` is imported keeps numba's large model
    (so the test above can fail), with a warning, and gives the same bits."""
    small, large = compiled[True], compiled[False]
    assert large["movabs"] > 0
    assert large["warned"]
    assert small["value"] == large["value"]

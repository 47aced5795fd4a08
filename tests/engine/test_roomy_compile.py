"""Numba compiles inside one roomy Python frame (``engine._jit.ROOMY_COMPILE``).

CPython maps a 16 KiB chunk of its frame stack each time a call needs room past the last chunk
and unmaps it when that call returns; numba's recursive compiler crossed chunk boundaries
~100 000 times in a first compile of the single-run kernels, each a fresh mapping and its page
faults. ``engine._jit`` runs every compile begun from Python in a frame with 65 536 unused local
slots, whose chunk of 1 MiB holds the compiler's frames. Each case compiles ``loop._wind_lanes``
in a fresh process and a fresh cache, once as the engine does and once with the setting off:
the compile must run in the roomy frame (numba's ``numba:compile`` events see it on the stack,
also for a compile begun in another thread), take clearly fewer page faults, and give the same
bits.
"""

from __future__ import annotations

from typing import Any

import pytest

from tests.engine.helpers import fresh_compile_on_off

SCRIPT = """
import hashlib, json, resource, sys, threading
import numpy as np
from numba.core import event
import engine._jit
engine._jit.ROOMY_COMPILE = sys.argv[1] == "1"
from engine.core.loop import _wind_lanes, _wind_index

class Frames(event.Listener):
    seen = []
    def on_start(self, ev):
        f, slots = sys._getframe(), 0
        while f is not None:
            if f.f_code.co_name == "_call_in_roomy_frame":
                slots = max(slots, f.f_code.co_nlocals)
            f = f.f_back
        self.seen.append(slots)
    def on_end(self, ev):
        pass

rng = np.random.default_rng(7)
mean, turb = rng.normal(size=(3, 3)), rng.normal(size=(3, 50, 3))
with event.install_listener("numba:compile", Frames()):
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    wm, tb = _wind_lanes(mean, turb, np.array([2, 0, 1, 1]), 4)
    faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before
    in_thread = len(Frames.seen)
    worker = threading.Thread(target=_wind_index, args=(0.5, 0.1, 10))
    worker.start()
    worker.join()
print(json.dumps({"faults": faults, "slots": Frames.seen[:in_thread],
                  "thread_slots": Frames.seen[in_thread:],
                  "bits": hashlib.sha256(wm.tobytes() + tb.tobytes()).hexdigest()}))
"""


@pytest.fixture(scope="module")
def compiled(tmp_path_factory: pytest.TempPathFactory) -> dict[bool, dict[str, Any]]:
    folder = tmp_path_factory.mktemp("roomy")
    return fresh_compile_on_off(SCRIPT, folder)


def test_every_compile_runs_in_the_roomy_frame(compiled: dict[bool, dict[str, Any]]) -> None:
    from engine._jit import ROOMY_FRAME_SLOTS

    roomy, plain = compiled[True], compiled[False]
    assert len(roomy["slots"]) >= 2  # _wind_lanes and its callee _wind_fill
    assert min(roomy["slots"]) >= ROOMY_FRAME_SLOTS, roomy["slots"]
    assert roomy["thread_slots"] and min(roomy["thread_slots"]) >= ROOMY_FRAME_SLOTS
    assert max(plain["slots"] + plain["thread_slots"]) == 0  # the switch turns it off


def test_the_roomy_frame_saves_page_faults_and_changes_no_bits(
    compiled: dict[bool, dict[str, Any]],
) -> None:
    roomy, plain = compiled[True], compiled[False]
    # Measured 9 900 against 16 700 (the chunks' mappings); each is a fresh cache's compile.
    assert roomy["faults"] < 0.8 * plain["faults"], (roomy["faults"], plain["faults"])
    assert roomy["bits"] == plain["bits"]

"""The one numba decorator of the project, and where its compiled code is cached.

Every kernel is compiled with the same options: nopython, ``cache=True``, ``nogil=True`` and
``error_model="numpy"`` (no Python exceptions for a division by zero, which also lets LLVM
vectorise loops) and a few ``fastmath`` flags without reassociation, so that a seeded run stays
bit-for-bit repeatable.

Numba's cache keys a compiled function on its *own* source file only: a kernel whose callee in
another file changed would load stale machine code. So the cache lives in a folder named after a
hash of the kernels' source files (this one and ``engine/core/``, the only place kernels may
live: a test checks it); editing any of them moves the cache to a new folder.
The root is ``$NUMBA_CACHE_DIR`` when set (CI sets a fresh one), else
``$XDG_CACHE_HOME/mission-energy/numba`` (``~/.cache/...``).

Several processes may compile into one cache folder at once (the server's warm-up compiles the
kernels in parallel, ``app.system.warmup``). Numba writes each file atomically (tmp + rename),
but it adds a signature to a function's index by read-modify-write: two processes saving two
signatures of one function (``derivatives`` with 1 and with 16 lanes) at the same time both
read the old index, both pick the same data file name, and the last writer wins: one signature
is lost and the index may point at the other one's machine code. :func:`_locked_save` holds an
exclusive ``flock`` on the folder's lock file around that read-modify-write (numba 0.68.1's
``IndexDataCacheFile.save``); loading takes no lock (the files it reads are replaced whole).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import threading
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, TypeVar, cast

import llvmlite.binding as llvm
import numba
from numba.core import caching, codegen, sigutils
from numba.core.dispatcher import Dispatcher
from numba.core.registry import cpu_target

try:
    import fcntl
except ImportError:  # pragma: no cover (Windows: numba's unlocked save, one compiler at a time)
    fcntl = None  # type: ignore[assignment]

__all__ = ["cache_dir", "njit"]

F = TypeVar("F", bound=Callable[..., Any])

_ENGINE_DIR = Path(__file__).resolve().parent


def _kernel_sources() -> list[Path]:
    """The files kernels are compiled from: this one and ``engine/core`` (where kernels live)."""
    return [_ENGINE_DIR / "_jit.py", *sorted((_ENGINE_DIR / "core").rglob("*.py"))]


def _source_hash() -> str:
    digest = hashlib.sha256()
    for path in _kernel_sources():
        digest.update(path.relative_to(_ENGINE_DIR).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _cache_root() -> Path:
    env = os.environ.get("NUMBA_CACHE_DIR")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg) if xdg else Path.home() / ".cache"
    return base / "mission-energy" / "numba"


def cache_dir() -> Path:
    """Folder holding the compiled kernels of this version of the engine source."""
    return _cache_root() / _source_hash()


numba.config.CACHE_DIR = str(cache_dir())  # type: ignore[attr-defined]

#: LLVM's limit on the comparisons its loop vectoriser makes while merging the runtime alias
#: checks of a loop's pointers into ranges (``-memory-check-merge-threshold``, default 100).
#: The autopilot's lane loop reads and writes ~150 rows of four arrays: past the default it
#: stops merging and checks row against row, 204 compare-and-branch pairs (~900 instructions)
#: per call, before 4 iterations of ~830; merged, 6 (docs/performance.md, 2e). The checks
#: only decide whether the vector loop may run, so the results do not change. A process-wide
#: LLVM option, set before the first compile (numba's cache does not record it: the source
#: hash of this file keys the cache folder, so kernels cached without it are not loaded).
MEMORY_CHECK_MERGE_THRESHOLD = 10000
llvm.set_option("", f"-memory-check-merge-threshold={MEMORY_CHECK_MERGE_THRESHOLD}")
#: LLVM vectorises a loop whose constant trip count is below ``-vectorizer-min-trip-count``
#: (default 16) only where it needs no runtime checks, and the lane loops need alias checks:
#: without this the 4-lane kernel (``engine.core.loop.fly_quad``) ran scalar, 490 ns per
#: lane-step at dt = 1 ms against 240 with it (159 for a 16-lane block; docs/performance.md
#: §5d). The one- and 16-lane kernels run as fast, bit for bit, with it (§5d). Like the option
#: above: process-wide, set before the first compile, keys the cache through this file's hash.
VECTORIZER_MIN_TRIP_COUNT = 4
llvm.set_option("", f"-vectorizer-min-trip-count={VECTORIZER_MIN_TRIP_COUNT}")

#: Numba JIT-compiles x86-64 code for LLVM's large code model ("jitdefault", static
#: relocations): every floating-point constant is read through a ``movabsq`` of its 64-bit
#: address into a register, then a load (131 ``movabsq`` in the single run's derivative
#: function, 1 097 instructions). In the small code model with position-independent code the
#: constants are RIP-relative operands of the instruction that uses them (0 ``movabsq``, 968
#: instructions): the same operations, the same results bit for bit, fewer instructions and
#: registers; the single run ~4 % faster at 1 ms, the 16-lane block unchanged
#: (docs/performance.md §2h). It needs each compiled object's code and constants within 2 GiB
#: of each other, which llvmlite's memory manager guarantees: it reserves one block for all of
#: an object's sections (llvmlite PR #1009, numba's default on AArch64). External symbols
#: (libm, numba's runtime) are reached through the object's GOT, as in a shared library. Set
#: before the first compile, process-wide, like the LLVM options above; kernels cached without
#: it are not loaded (this file's hash keys the cache folder).
SMALL_CODE_MODEL = True
_jit_tm_options: Callable[[Any, dict[str, Any]], None] = codegen.JITCPUCodegen._customize_tm_options


def _small_code_model(self: codegen.JITCPUCodegen, options: dict[str, Any]) -> None:
    """Numba's JIT target-machine options, in the small code model with PIC on x86-64."""
    _jit_tm_options(self, options)
    if SMALL_CODE_MODEL and options.get("reloc") == "static":  # x86 (numba: "static" there)
        options["reloc"], options["codemodel"] = "pic", "small"


if getattr(codegen.JITCPUCodegen._customize_tm_options, "__name__", "") != "_small_code_model":
    if "_toplevel_target_context" in cpu_target.__dict__:  # numba compiled before this import
        warnings.warn("numba's CPU target was made before engine._jit was imported: the "
                      "kernels compile in numba's large code model (slower, same results)",
                      RuntimeWarning, stacklevel=2)  # fmt: skip
    codegen.JITCPUCodegen._customize_tm_options = _small_code_model  # type: ignore[method-assign]
    numba.config.USE_LLVMLITE_MEMORY_MANAGER = True  # type: ignore[attr-defined]

#: Numba links the module of every kernel a kernel calls into the caller's compiled library
#: (each library carries its own copy of its callees) and marks the copies ``linkonce_odr``:
#: weak symbols, so that copies in several libraries may coexist. Nothing outside a library
#: calls them (numba looks up a library's own entry points only), but a weak function keeps its
#: signature: each array argument stays seven words (meminfo, parent, size, item size, data
#: pointer, shape, stride) although the kernels read the data pointer alone, so the single run's
#: four calls of ``derivatives`` per step each pushed ~30 words on the stack and went through
#: the PLT (276 ``push`` in the time loop of the kernel, a third of its samples by
#: ``tests/benchmarks/perf_kernel.py``). Made internal before numba optimises the library,
#: LLVM drops the words no callee reads (dead-argument elimination), passes the rest in
#: registers (11 ``push`` left), calls directly and inlines the callees called once
#: (``control``): the same operations on the same numbers, bit for bit; the single long survey
#: 13 % faster at both steps, the 16-lane block unchanged (docs/performance.md §2i). Applied
#: to every library compiled after this import, process-wide; kernels cached without it are
#: not loaded (this file's hash keys the cache).
INTERNAL_CALLEES = True
_optimize_final_module: Callable[[Any], None] = codegen.CPUCodeLibrary._optimize_final_module


def _internal_callees(self: codegen.CPUCodeLibrary) -> None:
    """Numba's optimisation of a library's final module, with its linked-in callees internal."""
    if INTERNAL_CALLEES:
        for fn in self._final_module.functions:
            if not fn.is_declaration and fn.linkage == llvm.Linkage.linkonce_odr:
                fn.linkage = "internal"
    _optimize_final_module(self)


if getattr(codegen.CPUCodeLibrary._optimize_final_module, "__name__", "") != "_internal_callees":
    codegen.CPUCodeLibrary._optimize_final_module = _internal_callees  # type: ignore[method-assign]

#: CPython (3.11 and later) keeps the frames of a thread's Python calls on a data stack of
#: chunks, 16 KiB each, mapped (``mmap``) when a call needs room past the last chunk and unmapped
#: as soon as that call returns. Numba's compiler is deeply recursive (a kernel's callees compile
#: inside its type inference), so its calls cross chunk boundaries back and forth: a first
#: compile of the single-run kernels mapped and unmapped a 16 KiB chunk 101 082 times (``strace
#: -c``), and its page faults made 3-4 s of system time of a ~20 s compile (``os.times()``; the
#: 16-lane block's group took 18.9-21.7 s of CPU so and 14.5-16.6 s in the roomy frame below,
#: alternately, docs/performance.md §6). A compile begun from Python therefore runs inside one
#: frame with :data:`ROOMY_FRAME_SLOTS` unused local slots (8 bytes each, never read): CPython
#: gives that frame a chunk of its own, the next power of two above its size (1 MiB), and the
#: compiler's frames fit in the rest of it. Nothing else changes: the same compiles, the same
#: machine code. ``ROOMY_COMPILE = False`` (before a compile) compiles as numba does, for an A/B.
ROOMY_COMPILE = True
ROOMY_FRAME_SLOTS = 65536
_roomy = threading.local()
_dispatcher_compile: Callable[..., Any] = Dispatcher.compile


def _call_in_roomy_frame(fn: Callable[..., Any], *args: Any) -> Any:
    """``fn(*args)``, called from a frame with :data:`ROOMY_FRAME_SLOTS` more local slots."""
    return fn(*args)


with contextlib.suppress(AttributeError, TypeError, ValueError):  # an interpreter without them
    _code = _call_in_roomy_frame.__code__
    _call_in_roomy_frame.__code__ = _code.replace(
        co_varnames=_code.co_varnames + tuple(f"_slot{i}" for i in range(ROOMY_FRAME_SLOTS)),
        co_nlocals=_code.co_nlocals + ROOMY_FRAME_SLOTS,
    )


def _roomy_compile(self: Dispatcher, sig: Any) -> Any:
    """Numba's ``Dispatcher.compile``; the outermost one of a thread in a roomy frame."""
    args, _ = sigutils.normalize_signature(sig)  # type: ignore[no-untyped-call]
    if not ROOMY_COMPILE or getattr(_roomy, "inside", False) or tuple(args) in self.overloads:
        # Numba's own: switched off, a callee's compile (inside the roomy frame already), or a
        # signature this dispatcher has (0.02 ms; a roomy frame costs ~0.45 ms to set up).
        return _dispatcher_compile(self, sig)
    _roomy.inside = True
    try:
        return _call_in_roomy_frame(_dispatcher_compile, self, sig)
    finally:
        _roomy.inside = False


if getattr(Dispatcher.compile, "__name__", "") != "_roomy_compile":
    Dispatcher.compile = _roomy_compile  # type: ignore[method-assign]

#: The lock file of a cache folder (one per folder numba writes in).
LOCK_NAME = ".index.lock"

_unlocked_save: Callable[[Any, Any, Any], None] = caching.IndexDataCacheFile.save


@contextlib.contextmanager
def _folder_lock(folder: str) -> Iterator[None]:
    if fcntl is None:  # pragma: no cover
        yield
        return
    os.makedirs(folder, exist_ok=True)
    fd = os.open(os.path.join(folder, LOCK_NAME), os.O_RDWR | os.O_CREAT, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # releases the lock


def _locked_save(self: caching.IndexDataCacheFile, key: Any, data: Any) -> None:
    """``IndexDataCacheFile.save`` under the folder's lock (see the module's docstring)."""
    with _folder_lock(self._cache_path):
        _unlocked_save(self, key, data)


if getattr(caching.IndexDataCacheFile.save, "__name__", "") != "_locked_save":
    caching.IndexDataCacheFile.save = _locked_save  # type: ignore[method-assign]

#: Fast-math flags that keep results deterministic on a given machine and keep NaN/Inf checks
#: meaningful (no ``nnan``/``ninf``: divergence is detected with ``isfinite``): reciprocal
#: division and no signed zeros. No ``contract``: LLVM fuses multiply-adds into FMA differently
#: in vectorised and scalar code, and a run flown in a block of lanes must give the numbers of
#: the same run flown alone (``engine.core.loop``).
_FASTMATH = {"arcp", "nsz"}


def njit(func: F) -> F:
    """Compile ``func`` in nopython mode with the project-wide options.

    This routine is the only place where numba's decorator is called.
    """
    return cast(
        F,
        numba.njit(  # noqa: TID251 (the one allowed use)
            func, cache=True, nogil=True, error_model="numpy", fastmath=_FASTMATH
        ),
    )



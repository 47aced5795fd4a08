"""The numba kernel cache as the service sees it: cold or warm, writable, and who compiled.

Every kernel is compiled with ``cache=True`` (:mod:`engine._jit`): the first process that runs
a kernel compiles it (tens of seconds for all of them) and writes the machine code under
:func:`engine._jit.cache_dir`; a later process loads it in about a second. The local executor
uses this to compile once (:class:`app.executor.LocalProcessExecutor`): on a cold cache it
compiles the kernels in a few processes at once, one per CPU (:mod:`app.system.warmup`), and
then starts the workers, which load what those processes wrote.

Cold or warm is told by a marker written in the cache folder once a warm-up has finished
(:func:`marker_path`): the compile time it took, and what numba keys its cache on besides the
folder (named after a hash of the kernel sources): the engine's absolute path (numba keeps the
code compiled from each source folder in a sub-folder named after that path, so two checkouts of
the same code share the folder but not the code), the Python and numba versions and each
kernel source file's modification time and size (numba recompiles a kernel whose source file's
stamp changed, e.g. after a fresh clone). A marker that differs in any of them is cold.

:func:`worker_report` runs in a worker and says how many kernel signatures that process compiled
and how many it loaded from the cache (numba's dispatcher statistics).
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import logging
import os
import sys
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numba

import engine

__all__ = ["DEFAULT_COMPILE_S", "MARKER", "CacheState", "inspect_cache", "later_groups",
           "log_workers", "marker_path", "record_compile", "record_later",
           "worker_report"]  # fmt: skip

_log = logging.getLogger("app.executor")  # the executor's log: these lines are its start

#: The warm markers' file names begin so (then a hash of the engine's path, then ``.json``).
MARKER = "mission-energy-warm"

#: How long the first compile takes when no full compile was measured on this machine yet (s).
#: An estimate from the parallel warm-up (``app.system.warmup``) into an empty cache on the
#: 2-core CI machine: on 2026-12-18, with numba compiling in a roomy frame (``engine._jit``),
#: a fresh clone's first ``serve`` logged "kernels compiled in" 15.5-19.4 s at load 1.4-2.1
#: (docs/benchmarks.md, Session 19); busier machines took up to twice as long before. 25 s
#: for a machine about as busy as this one usually is.
DEFAULT_COMPILE_S = 25.0

#: The lock file of a cache folder, the one ``engine._jit`` takes around numba's index saves:
#: the marker's read-modify-write (:func:`record_later`) holds it too.
LOCK_NAME = ".index.lock"

_ENGINE_DIR = Path(engine.__file__).resolve().parent
_ENGINE_KEY = hashlib.sha256(str(_ENGINE_DIR).encode()).hexdigest()[:12]


@dataclass(frozen=True)
class CacheState:
    """What the server found in the numba cache before starting the workers."""

    #: The cache folder of this version of the kernel sources (what the workers use too).
    folder: Path
    #: A file can be created in it (else every process compiles for itself).
    writable: bool
    #: A finished warm-up left its marker there for these sources, Python and numba.
    warm: bool
    #: Expected compile time (s): the last one measured in a sibling folder, else the default.
    estimate_s: float
    #: Why the folder is not writable.
    reason: str | None = None


def _sources() -> list[Path]:
    # The files kernels are compiled from (engine._jit hashes the same ones into the folder).
    return [_ENGINE_DIR / "_jit.py", *sorted((_ENGINE_DIR / "core").rglob("*.py"))]


def marker_path(folder: Path) -> Path:
    """The warm marker of this engine checkout in the cache folder ``folder``."""
    return folder / f"{MARKER}-{_ENGINE_KEY}.json"


def _identity() -> dict[str, Any]:
    stamps = {}
    for path in _sources():
        st = path.stat()
        stamps[path.relative_to(_ENGINE_DIR).as_posix()] = [st.st_mtime, st.st_size]
    return {"engine": str(_ENGINE_DIR), "python": f"{sys.version_info[0]}.{sys.version_info[1]}",
            "numba": numba.__version__, "sources": stamps}  # fmt: skip


def _read(path: Path) -> dict[str, Any] | None:
    try:
        value = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return value if isinstance(value, dict) else None


def _estimate_s(folder: Path) -> float:
    """The compile time of the most recent FULL compile there or beside ``folder`` (other
    engines): a warm-up that loaded kernels an earlier one had left measured only the rest."""
    markers = []
    with contextlib.suppress(OSError):
        markers = sorted(folder.parent.glob(f"*/{MARKER}*.json"), key=lambda p: p.stat().st_mtime)
    for path in reversed(markers):
        marker = _read(path)
        if marker and marker.get("full") is True and isinstance(marker.get("compile_s"),
                                                                 (int, float)):  # fmt: skip
            return float(marker["compile_s"])
    return DEFAULT_COMPILE_S


def inspect_cache() -> CacheState:
    """Check the cache folder: create it, try a file in it, read the marker (blocking I/O)."""
    folder = engine.kernel_cache_dir()
    estimate = _estimate_s(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        return CacheState(folder, writable=False, warm=False, estimate_s=estimate,
                          reason=exc.strerror or str(exc))  # fmt: skip
    marker = _read(marker_path(folder))
    warm = marker is not None and marker.get("identity") == _identity()
    return CacheState(folder, writable=True, warm=warm, estimate_s=estimate)


@contextlib.contextmanager
def _locked(folder: Path) -> Iterator[None]:
    fd = os.open(folder / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # releases the lock


def _write(folder: Path, body: dict[str, Any]) -> None:
    # Atomically (tmp + rename): a reader finds the old marker or the new one, whole.
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=".marker-")
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(body, f)
        os.replace(tmp, marker_path(folder))
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def record_compile(state: CacheState, compile_s: float, report: dict[str, Any]) -> None:
    """Write the marker: the cache of ``state.folder`` is warm (atomically: tmp + rename).

    ``report``: the warm-up's totals (``app.system.warmup.summarize``): signatures
    ``compiled``, ``loaded`` from what the cache held before, ``shared`` between its processes,
    ``full`` (nothing loaded from before: ``compile_s`` measured a whole compile, which
    :func:`inspect_cache` may then give as the next estimate) and ``processes``; with
    ``specialised``, the kernels compiled more than twice (``warmup.specialised``), if given.
    The marker then lists no later group (``later``: :func:`record_later`): the cache was cold,
    so what an older marker listed was compiled from other sources.
    """
    body: dict[str, Any] = {
        "compile_s": round(compile_s, 1), "compiled": report.get("compiled"),
        "loaded": report.get("loaded"), "shared": report.get("shared"),
        "full": report.get("full") is True, "processes": report.get("processes"),
        "specialised": report.get("specialised"), "later": [], "identity": _identity(),
    }  # fmt: skip
    with _locked(state.folder):
        _write(state.folder, body)


def later_groups(folder: Path) -> list[str]:
    """The groups compiled after ``/ready`` (``app.system.warmup.LATER``) that the cache
    ``folder`` holds for these sources, as its marker lists them (``later``; none where the
    marker is missing, is of other sources, or is older than the field: blocking I/O)."""
    marker = _read(marker_path(folder))
    if marker is None or marker.get("identity") != _identity():
        return []
    later = marker.get("later")
    return [str(g) for g in later] if isinstance(later, list) else []


def record_later(folder: Path, groups: list[str]) -> bool:
    """Add ``groups`` (compiled after ``/ready`` by this process) to the marker's ``later``,
    keeping the rest of it: under the folder's lock, atomically. False (nothing written) where
    the marker is missing or of other sources (the cache is not warm for these)."""
    with _locked(folder):
        marker = _read(marker_path(folder))
        if marker is None or marker.get("identity") != _identity():
            return False
        before = marker.get("later")
        have = [str(g) for g in before] if isinstance(before, list) else []
        _write(folder, marker | {"later": sorted(set(have) | set(groups))})
    return True


def worker_report(keys: bool = False) -> dict[str, Any]:
    """In a worker: its pid, numba cache folder, and the kernel signatures it compiled and
    loaded from the cache since it started (numba's per-dispatcher cache hits and misses);
    with ``keys``, also which (``compiled_keys``, ``loaded_keys``: ``module.function(types)``).
    """
    from numba.core.dispatcher import Dispatcher

    compiled: list[str] = []
    loaded: list[str] = []
    seen: set[int] = set()
    for name, module in list(sys.modules.items()):
        if not (name == "engine" or name.startswith("engine.")) or module is None:
            continue
        for value in list(vars(module).values()):
            if isinstance(value, Dispatcher) and id(value) not in seen:
                seen.add(id(value))
                stats = value.stats
                fn = f"{value.py_func.__module__}.{value.py_func.__qualname__}"
                for counter, into in ((stats.cache_misses, compiled), (stats.cache_hits, loaded)):
                    for sig, n in counter.items():
                        into.extend([f"{fn}{sig}"] * n)
    folder = str(numba.config.CACHE_DIR)  # type: ignore[attr-defined]
    report: dict[str, Any] = {"pid": os.getpid(), "cache_dir": folder,
                              "compiled": len(compiled), "loaded": len(loaded)}  # fmt: skip
    if keys:
        report["compiled_keys"], report["loaded_keys"] = compiled, loaded
    return report


def log_workers(reports: list[dict[str, Any]], state: CacheState | None,
                compiled: dict[int, int], t0: float) -> None:  # fmt: skip
    """Log each warm worker's report (``app.worker.warm_report``): signatures loaded and
    compiled, and when it started, had its imports and was warm (seconds after ``t0``, the
    executor's start, s since the epoch); warn where one uses another cache folder than
    ``state``'s or compiled more than ``compiled`` says its process did as a compile process
    (pid -> signatures; none for a worker that was not one)."""
    for r in sorted(reports, key=lambda r: r["pid"]):
        times = r.get("times") or {}
        at = ", ".join(f"{what} {times[key] - t0:+.1f} s" for key, what in
                       (("process", "started"), ("imported", "imported"), ("warm", "warm"))
                       if times.get(key) is not None)  # fmt: skip
        role = " (a compile process)" if r["pid"] in compiled else ""
        later = ("; later groups loaded: " + ", ".join(r["later"]) + " (4-lane calls on)"
                 if r.get("later") else "")  # fmt: skip
        _log.info("worker %d warm: %d kernel signatures loaded from the cache, %d compiled%s%s%s",
                  r["pid"], r["loaded"], r["compiled"], role,
                  f"; {at} after the executor's start" if at else "", later)  # fmt: skip
        if state is None:
            continue
        extra = r["compiled"] - compiled.get(r["pid"], 0)
        if r["cache_dir"] != str(state.folder):
            _log.warning("worker %d uses the numba cache %s, not the server's %s",
                         r["pid"], r["cache_dir"], state.folder)  # fmt: skip
        elif extra > 0:
            _log.warning("worker %d compiled %d kernel signatures itself although the cache %s "
                         "was warm", r["pid"], extra, state.folder)  # fmt: skip

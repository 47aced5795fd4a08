"""Stopping a process pool at once: what the executor and the background compile share."""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor

__all__ = ["kill_pool"]


def kill_pool(pool: ProcessPoolExecutor) -> None:
    """Kill the pool's processes (running work is lost), shut it down, reap them (blocking:
    call it in a thread from the event loop)."""
    procs = list((getattr(pool, "_processes", None) or {}).values())
    for proc in procs:
        if proc.is_alive():
            proc.kill()
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        proc.join(timeout=5)

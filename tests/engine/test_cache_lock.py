"""Two processes writing one numba cache index at once lose nothing (``engine._jit`` lock).

The server's warm-up compiles the kernels in several processes into one cache folder, and they
save different signatures of the same functions (``derivatives`` with 1 and with 16 lanes) at
the same moments. Numba's ``IndexDataCacheFile.save`` is a read-modify-write of the function's
index: unlocked, two writers both take the same data file name and the last index written
wins. Here two real processes save 150 signatures each of one "function" into one real folder,
started together: every key must be in the index and load its own data.
"""

from __future__ import annotations

import multiprocessing as mp
from pathlib import Path

from numba.core import caching

N_KEYS = 150


def _writer(folder: str, who: int, barrier: mp.synchronize.Barrier, locked: bool) -> None:
    import engine._jit as jit  # installs the lock (as every engine import does)

    if not locked:  # for checking by hand that the test sees the race: numba's own save
        caching.IndexDataCacheFile.save = jit._unlocked_save  # type: ignore[method-assign]
    f = caching.IndexDataCacheFile(folder, "derivatives-27.py311", "stamp")
    barrier.wait()
    for i in range(N_KEYS):
        f.save(("sig", who, i), ("code of", who, i))


def _run(folder: Path, locked: bool = True) -> caching.IndexDataCacheFile:
    ctx = mp.get_context("spawn")
    barrier = ctx.Barrier(2)
    procs = [ctx.Process(target=_writer, args=(str(folder), who, barrier, locked))
             for who in (0, 1)]  # fmt: skip
    for p in procs:
        p.start()
    for p in procs:
        p.join(120)
        assert p.exitcode == 0
    return caching.IndexDataCacheFile(str(folder), "derivatives-27.py311", "stamp")


def test_two_processes_saving_signatures_at_once_keep_every_one(tmp_path: Path) -> None:
    f = _run(tmp_path)
    index = f._load_index()
    assert len(index) == 2 * N_KEYS
    assert len(set(index.values())) == 2 * N_KEYS  # one data file per signature
    for who in (0, 1):
        for i in range(N_KEYS):
            assert f.load(("sig", who, i)) == ("code of", who, i)


if __name__ == "__main__":  # python tests/engine/test_cache_lock.py: the same, unlocked
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        g = _run(Path(tmp), locked=False)
        idx = g._load_index()
        wrong = sum(g.load(k) != ("code of", *k[1:]) for k in idx)
        print(f"unlocked: {len(idx)} of {2 * N_KEYS} keys in the index, {wrong} load other data")

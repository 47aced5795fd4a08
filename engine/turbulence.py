"""Seeded Dryden turbulence on a time grid, in NED (Eq. 25-31), for the flight kernel to
interpolate.

A run's turbulence is planned first (:func:`turbulence_plan`: the filters, the heading, how many
samples: cheap) and drawn and filtered later (:func:`fill_turbulence`), straight into the array
the kernel reads: a batch fills each block's runs in the thread that flies the block
(``engine.batch``), where the seeded draws and the filter (both release the GIL) overlap the
other threads' kernels. :func:`turbulence_ned` does both for one run.
"""

from __future__ import annotations

import math
import operator
import threading
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from engine.core import layout as L
from engine.core.gauss import MT_N, mt19937_seed, standard_normal_fill
from engine.core.wind import dryden_filters, dryden_ned, dryden_scales
from engine.mission import MissionSpec
from engine.wind import PAPER_TURBULENCE_SEEDS, WindSpec

__all__ = [
    "PAPER_TURBULENCE_SEEDS",
    "NoiseBank",
    "NoiseNeed",
    "Streams",
    "TurbulencePlan",
    "draw_noise",
    "draw_seeded",
    "draw_streams",
    "fill_turbulence",
    "steps_within",
    "turbulence_ned",
    "turbulence_plan",
]


class NoiseNeed(NamedTuple):
    """The white noise one run's turbulence needs: its seed triple and its sample count
    (:func:`noise_need`; a :class:`TurbulencePlan` has the same two fields)."""

    seeds: tuple[int, int, int]
    n: int


def noise_need(wind: WindSpec, duration_s: float) -> NoiseNeed | None:
    """The seeds and sample count of the turbulence of a ``duration_s`` flight in ``wind``
    (None without turbulence): what :func:`turbulence_plan` plans, without the filters, so
    that a batch can size its buffers and its :class:`NoiseBank` before planning its runs."""
    if not wind.turbulence or wind.speed_m_s <= 0.0:
        return None
    seeds = (int(wind.seeds[0]), int(wind.seeds[1]), int(wind.seeds[2]))
    return NoiseNeed(seeds, math.ceil(duration_s / wind.turbulence_dt_s) + 2)


@dataclass(frozen=True)
class TurbulencePlan:
    """What one run's turbulence is made of: its seeds, its discrete Dryden filters
    (:func:`engine.core.wind.dryden_filters`), the wind's heading and the number of samples."""

    seeds: tuple[int, int, int]
    n: int
    ad: NDArray[np.float64]
    ld: NDArray[np.float64]
    c: NDArray[np.float64]
    l0: NDArray[np.float64]
    cos_chi: float
    sin_chi: float


def turbulence_plan(wind: WindSpec, mission: MissionSpec, route: NDArray[np.float64],
                    duration_s: float) -> TurbulencePlan | None:  # fmt: skip
    """The plan of the turbulence :func:`turbulence_ned` returns; None without turbulence."""
    need = noise_need(wind, duration_s)
    if need is None:
        return None
    altitude = wind.turbulence_altitude_m
    if altitude is None:
        altitude = float(-route[:, L.R_Z].min())
    airspeed = wind.turbulence_airspeed_m_s
    if airspeed is None:
        airspeed = max(wind.speed_m_s + mission.cruise_speed_m_s, 1.0)
    lengths, sigmas = dryden_scales(altitude, wind.speed_m_s)
    ad, ld, c, l0 = dryden_filters(lengths, sigmas, airspeed, wind.turbulence_dt_s)
    chi = wind.from_azimuth_rad + math.pi  # the direction the wind blows towards
    return TurbulencePlan(seeds=need.seeds, n=need.n,
                          ad=ad, ld=ld, c=c, l0=l0, cos_chi=math.cos(chi),
                          sin_chi=math.sin(chi))  # fmt: skip


#: The white noise of the three streams as three arrays (n + 1, 2) (:func:`draw_streams`).
Streams = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]
#: ... or as one array (3, n + 1, 2) (:func:`draw_noise`).
Noise = NDArray[np.float64] | Streams


def fill_turbulence(plan: TurbulencePlan | None, noise: Noise | None,
                    out: NDArray[np.float64]) -> None:
    """Write a run's turbulence into ``out`` (rows >= ``plan.n``, 3; C-contiguous): the plan's
    samples, then its last sample repeated; zeros without turbulence (the mean wind alone).

    ``noise``: at least ``plan.n + 1`` rows of the plan's seeds' white noise (:func:`draw_noise`
    or :func:`draw_streams`).
    """
    if plan is None:
        out[:] = 0.0
        return
    if noise is None:
        raise ValueError("a turbulence plan needs its seeds' noise")
    dryden_ned(plan.ad, plan.ld, plan.c, plan.l0, noise, plan.cos_chi, plan.sin_chi,
               out[: plan.n])  # fmt: skip
    out[plan.n :] = out[plan.n - 1]


def turbulence_ned(wind: WindSpec, mission: MissionSpec, route: NDArray[np.float64],
                   duration_s: float) -> NDArray[np.float64]:  # fmt: skip
    """Seeded Dryden turbulence in NED on the grid ``k * wind.turbulence_dt_s`` (m/s).

    The longitudinal component lies along the mean wind (north when there is none), the lateral
    one 90° to its right, the vertical one down. Returns an empty array without turbulence.
    """
    plan = turbulence_plan(wind, mission, route, duration_s)
    if plan is None:
        return np.zeros((0, 3))
    ned = np.empty((plan.n, 3))
    fill_turbulence(plan, draw_streams(plan.seeds, plan.n), ned)
    return ned


#: The seeds ``RandomState(seed)`` takes as an integer (numpy's ``_legacy_seeding``).
SEED_MAX = 2**32 - 1


def draw_seeded(seed: int, out: NDArray[np.float64]) -> None:
    """Fill ``out`` (C-contiguous float64) with ``RandomState(seed).standard_normal(out.shape)``,
    bit for bit, by the compiled kernels of :mod:`engine.core.gauss`: the generator seeded as
    numpy seeds it for an integer (``mt19937_seed``, tested equal to ``get_state()``; 2 µs
    against ~160 µs for ``RandomState(seed).get_state()``), then drawn from
    (``standard_normal_fill``, 5.3 ns a normal against numpy's 22; releases the GIL;
    docs/performance.md §5f).
    """
    if out.dtype != np.float64 or not out.flags.c_contiguous:
        raise ValueError("the noise is drawn into a C-contiguous float64 array")
    index = operator.index(seed)
    if not 0 <= index <= SEED_MAX:  # numpy's check and message
        raise ValueError("Seed must be between 0 and 2**32 - 1")
    key = np.empty(MT_N, np.uint32)
    mt19937_seed(np.int64(index), key)
    standard_normal_fill(key, np.int64(MT_N), out.reshape(-1))


def draw_streams(seeds: tuple[int, int, int], n: int) -> Streams:
    """White noise of the three turbulence streams, each (n + 1, 2): one ``RandomState(seed)``
    per stream, filled in order (:func:`draw_seeded`), so that a longer draw starts with the
    numbers of a shorter one (tested). Three arrays as drawn: stacking them into one is a copy
    of them all."""
    u, v, w = (np.empty((n + 1, 2)) for _ in seeds)
    for seed, out in zip(seeds, (u, v, w), strict=True):
        draw_seeded(seed, out)
    return u, v, w


def draw_noise(seeds: tuple[int, int, int], n: int) -> NDArray[np.float64]:
    """:func:`draw_streams` as one array, shape (3, n + 1, 2)."""
    return np.stack(draw_streams(seeds, n))


def steps_within(n: int, turb_dt_s: float, dt_s: float) -> int:
    """How many steps from t = 0 (steps ``0 .. m - 1``) read their turbulence from the first
    ``n`` samples alone, as if the series went on: a flight that ends before step ``m`` is
    bit for bit the flight with a longer draw of the same seeds (whose first ``n`` samples are
    the same: the noise is a prefix of the longer draw's, and the filter is causal).

    The kernel (``engine.core.loop._wind_index``) interpolates step ``k`` at
    ``x = k * dt_s / turb_dt_s`` between samples ``int(x)`` and ``int(x) + 1``, the index
    capped at ``n - 2``: with ``x < n - 1`` it reads samples up to ``n - 1`` with the index
    and weight of any longer series; past it, the cap holds the last sample. ``m`` is the
    first step with ``x >= n - 2``: one sample short of that, because the kernel's division
    may be a product with the reciprocal (``fastmath`` ``arcp``, ``engine._jit``), a few ulp
    away from the quotient computed here.
    """
    if n < 3:
        return 0
    limit = float(n - 2)
    m = max(0, int(limit * turb_dt_s / dt_s) - 2)
    while m > 0 and (m - 1) * dt_s / turb_dt_s >= limit:
        m -= 1
    while m * dt_s / turb_dt_s < limit:
        m += 1
    return m


class NoiseBank:
    """The white noise of a batch's runs, for threads to share: each seed triple drawn once,
    as long as its longest run needs, and dropped once its last run has taken it
    (:meth:`take`). The triple's three streams are drawn one by one, each by the first
    thread that finds it undrawn and free, so two threads that want the same triple at once
    draw its streams in parallel (the draws release the GIL): the same numbers as
    :func:`draw_noise`.
    """

    def __init__(self, plans: Iterable[TurbulencePlan | NoiseNeed | None]) -> None:
        self._rows: dict[tuple[int, int, int], int] = {}
        self._users: dict[tuple[int, int, int], int] = {}
        for p in plans:
            if p is not None:
                self._rows[p.seeds] = max(self._rows.get(p.seeds, 0), p.n)
                self._users[p.seeds] = self._users.get(p.seeds, 0) + 1
        self._lock = threading.Lock()  # guards the dictionaries
        #: Per triple, one lock per stream, held while that stream is drawn.
        self._locks = {key: tuple(threading.Lock() for _ in range(3)) for key in self._rows}
        self._drawn: dict[tuple[int, int, int], list[bool]] = {k: [False] * 3 for k in self._rows}
        self._noise: dict[tuple[int, int, int], NDArray[np.float64]] = {}

    def take(self, plan: TurbulencePlan | None, while_waiting: Callable[[], None] | None = None,
             ) -> NDArray[np.float64] | None:  # fmt: skip
        """The noise of ``plan``'s seeds (None for no plan); each run takes it once.

        ``while_waiting``: called (once) when another thread is drawing a stream of the
        triple, before waiting for it: work for a thread that would otherwise idle."""
        if plan is None:
            return None
        key = plan.seeds
        with self._lock:
            noise = self._noise.get(key)
            if noise is None:
                noise = self._noise[key] = np.empty((3, self._rows[key] + 1, 2))
        locks, drawn = self._locks[key], self._drawn[key]
        busy = [i for i in range(3) if not self._draw(key, i, noise, locks[i], drawn, False)]
        if busy and while_waiting is not None:
            while_waiting()
        for i in busy:
            self._draw(key, i, noise, locks[i], drawn, True)
        with self._lock:
            self._users[key] -= 1
            if self._users[key] == 0:
                del self._noise[key]  # the array lives on while its last run reads it
        return noise

    def _draw(self, key: tuple[int, int, int], i: int, noise: NDArray[np.float64],
              lock: threading.Lock, drawn: list[bool], wait: bool) -> bool:  # fmt: skip
        """Draw stream ``i`` unless drawn; False if another thread holds it (``wait``: wait)."""
        if not lock.acquire(blocking=wait):
            return False
        try:
            if not drawn[i]:  # as draw_noise: RandomState(seed) filled in order
                draw_seeded(key[i], noise[i])
                drawn[i] = True
        finally:
            lock.release()
        return True

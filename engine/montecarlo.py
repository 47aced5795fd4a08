"""Monte-Carlo runs of one mission: normal disturbances, seeded draws, replayable runs (§3.5).

A :class:`MonteCarloSpec` says how many runs to fly, the seed, and a :class:`Normal` (mean
offset, standard deviation) for each parameter of :data:`DISTURBANCE_NAMES`. :func:`draw_runs`
turns it into a :class:`RunTable`: one row per run with the values that run flies, so any run
can be flown again alone (:meth:`RunTable.inputs` gives the ``simulate`` arguments of run k).
:func:`run_monte_carlo` flies a range of runs through :func:`engine.batch.simulate_batch`, a chunk
of runs per compiled call, and keeps per-run figures and the SOC and voltage of each run
resampled on a common time grid; ``engine.mcstats`` turns those into statistics and bands.

The draws are ``RandomState(seed).standard_normal((runs, len(DISTURBANCE_NAMES)))``, one row
per run in the column order of :data:`DISTURBANCE_NAMES`, whatever is disturbed: run k draws the
same numbers in a request of any size, and switching a parameter's deviation on or off does not
change the other parameters' draws.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from engine.api import (
    OFFSET_COLUMNS,
    OUTCOMES,
    SERIES_COLUMNS,
    SimOptions,
    WindSpec,
    nominal_duration_s,
)
from engine.batch import simulate_batch
from engine.core.layout import ST_CANCELLED as _CANCELLED
from engine.core.loop import LANES
from engine.errors import InvalidParameterError
from engine.mission import MissionSpec
from engine.navigation import flight_route
from engine.vehicle import VehicleParams

__all__ = [
    "BATCH_LANES",
    "DISTURBANCE_NAMES",
    "RESULT_COLUMNS",
    "Disturbances",
    "MonteCarloResult",
    "MonteCarloSpec",
    "Normal",
    "RunTable",
    "band_grid",
    "draw_runs",
    "run_monte_carlo",
]

#: Disturbed vehicle parameters: :class:`~engine.vehicle.VehicleParams` fields, SI units.
VEHICLE_NAMES = ("mass_kg", "ixx_kg_m2", "iyy_kg_m2", "izz_kg_m2", "battery_capacity_ah",
                 "battery_resistance_ohm", "avionics_power_w", "thrust_coefficient",
                 "torque_coefficient")  # fmt: skip
#: Disturbed wind parameters: mean speed (m/s) and the azimuth it blows from (rad).
WIND_NAMES = ("wind_speed_m_s", "wind_from_azimuth_rad")
#: Every disturbed parameter, in the column order of the draws and of :class:`RunTable`.
#: Initial-state entries are offsets from the mission's start (:data:`engine.api.OFFSET_COLUMNS`).
DISTURBANCE_NAMES = (*VEHICLE_NAMES[:4], *OFFSET_COLUMNS, *WIND_NAMES, *VEHICLE_NAMES[4:])

#: Per-run results kept by :func:`run_monte_carlo`, beside the drawn values.
RESULT_COLUMNS = ("energy_j", "flight_time_s", "final_soc_pct", "min_voltage_v", "max_current_a")

_SOC = SERIES_COLUMNS.index("soc_pct")
_VOLTAGE = SERIES_COLUMNS.index("battery_voltage_v")
_TIME = SERIES_COLUMNS.index("time_s")
#: Output kept per compiled call: bounds a chunk's memory (float64 series of every run).
_CHUNK_BYTES = 64 * 2**20
#: ``simulate_batch`` flies this many runs side by side once a call has at least as many:
#: chunks of runs are best a multiple of it.
BATCH_LANES = LANES


@dataclass(frozen=True)
class Normal:
    """A normal disturbance: ``mean`` offset added to the nominal value, standard deviation ``std``.

    Both are in the unit of the parameter they disturb (kg, kg m², m, m/s, rad, Ah, Ω, W, or
    none for the rotor coefficients).
    """

    mean: float = 0.0
    std: float = 0.0

    def __post_init__(self) -> None:
        for name in ("mean", "std"):
            value = getattr(self, name)
            if not isinstance(value, int | float) or not math.isfinite(value):
                raise InvalidParameterError(name, f"must be a finite number, got {value!r}")
        if self.std < 0.0:
            raise InvalidParameterError("std", f"must not be negative, got {self.std:g}")


_ZERO = Normal()


@dataclass(frozen=True)
class Disturbances:
    """One :class:`Normal` per parameter of :data:`DISTURBANCE_NAMES` (default: undisturbed)."""

    mass_kg: Normal = _ZERO
    ixx_kg_m2: Normal = _ZERO
    iyy_kg_m2: Normal = _ZERO
    izz_kg_m2: Normal = _ZERO
    north_m: Normal = _ZERO
    east_m: Normal = _ZERO
    down_m: Normal = _ZERO
    vn_m_s: Normal = _ZERO
    ve_m_s: Normal = _ZERO
    vd_m_s: Normal = _ZERO
    roll_rad: Normal = _ZERO
    pitch_rad: Normal = _ZERO
    yaw_rad: Normal = _ZERO
    wind_speed_m_s: Normal = _ZERO
    wind_from_azimuth_rad: Normal = _ZERO
    battery_capacity_ah: Normal = _ZERO
    battery_resistance_ohm: Normal = _ZERO
    avionics_power_w: Normal = _ZERO
    thrust_coefficient: Normal = _ZERO
    torque_coefficient: Normal = _ZERO

    def means(self) -> NDArray[np.float64]:
        """Mean offsets in :data:`DISTURBANCE_NAMES` order."""
        return np.array([getattr(self, n).mean for n in DISTURBANCE_NAMES], dtype=np.float64)

    def stds(self) -> NDArray[np.float64]:
        """Standard deviations in :data:`DISTURBANCE_NAMES` order."""
        return np.array([getattr(self, n).std for n in DISTURBANCE_NAMES], dtype=np.float64)

    def to_dict(self) -> dict[str, dict[str, float]]:
        """The disturbed parameters only, ``{name: {"mean": .., "std": ..}}``."""
        return {n: dataclasses.asdict(getattr(self, n)) for n in DISTURBANCE_NAMES
                if getattr(self, n) != _ZERO}  # fmt: skip

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Disturbances:
        """Inverse of :meth:`to_dict`; an unknown name or bad value names its field."""
        values: dict[str, Normal] = {}
        for name, spec in data.items():
            if name not in DISTURBANCE_NAMES:
                raise InvalidParameterError(f"disturbances.{name}", "is not a disturbed parameter")
            try:
                values[name] = spec if isinstance(spec, Normal) else Normal(**spec)
            except InvalidParameterError as exc:
                raise InvalidParameterError(f"disturbances.{name}.{exc.field}", exc.reason) from exc
        return cls(**values)


@dataclass(frozen=True)
class MonteCarloSpec:
    """How many runs to fly and what to disturb.

    Parameters
    ----------
    runs : int
        Number of runs, at least 1.
    seed : int
        Seed of the Mersenne Twister (``numpy.random.RandomState``); 0 as the paper. MATLAB's
        ``rng(0)`` seeds its twister as the reference implementation's default seed 5489 does
        (its first ``rand`` is 0.8147236863931789, the first value of ``RandomState(5489)``),
        and its ``randn`` uses a ziggurat transform where ``RandomState`` uses the polar method,
        so the paper's individual draws cannot be reproduced: their distribution is.
    disturbances : Disturbances
        What to disturb and by how much.
    vary_turbulence_seeds : bool
        Give run k its own Dryden noise streams (the wind's seeds plus 3 (k + 1)); by default
        every run flies the wind's own turbulence, and only the mean wind is disturbed.
    """

    runs: int
    seed: int = 0
    disturbances: Disturbances = field(default_factory=Disturbances)
    vary_turbulence_seeds: bool = False

    def __post_init__(self) -> None:
        if isinstance(self.runs, bool) or not isinstance(self.runs, int) or self.runs < 1:
            raise InvalidParameterError("runs", f"must be a positive integer, got {self.runs!r}")
        seed = self.seed
        if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**32:
            raise InvalidParameterError("seed", f"must be an integer in [0, 2^32), got {seed!r}")


#: Vehicle, wind and initial-state offset of one run (the arguments of ``simulate``).
RunInputs = tuple[VehicleParams, WindSpec, NDArray[np.float64]]


@dataclass(frozen=True)
class RunTable:
    """The drawn values of every run, and how to fly any one of them.

    ``values[k, j]`` is what run k flies for :data:`DISTURBANCE_NAMES` ``[j]``: the vehicle's
    and the wind's parameters as absolute values, the initial-state entries as offsets.
    ``turbulence_seeds[k]`` is run k's u-stream seed (v and w: the next two).
    """

    values: NDArray[np.float64]
    turbulence_seeds: NDArray[np.int64]
    vehicle: VehicleParams = field(repr=False)
    wind: WindSpec = field(repr=False)

    def __len__(self) -> int:
        return int(self.values.shape[0])

    def column(self, name: str) -> NDArray[np.float64]:
        """One parameter over the runs."""
        return self.values[:, DISTURBANCE_NAMES.index(name)]

    def inputs(self, k: int) -> RunInputs:
        """Vehicle, wind and initial offset of run ``k``: ``simulate`` with them replays it."""
        return run_inputs(self.vehicle, self.wind, self.values[k], int(self.turbulence_seeds[k]))


def run_inputs(vehicle: VehicleParams, wind: WindSpec, row: NDArray[np.float64],
               turbulence_seed: int) -> RunInputs:  # fmt: skip
    """The ``simulate`` inputs of one :class:`RunTable` row (raises, naming the parameter).

    A negative drawn wind speed flies as the same wind vector: the opposite speed, from the
    opposite azimuth. The azimuth is taken modulo 2π.
    """
    values = dict(zip(DISTURBANCE_NAMES, row.tolist(), strict=True))
    try:
        run_vehicle = vehicle.with_changes(**{n: values[n] for n in VEHICLE_NAMES})
    except InvalidParameterError as exc:
        raise InvalidParameterError(f"disturbances.{exc.field}", exc.reason) from exc
    speed, azimuth = values["wind_speed_m_s"], values["wind_from_azimuth_rad"]
    if speed < 0.0:
        speed, azimuth = -speed, azimuth + math.pi
    seeds = (turbulence_seed % 2**32, (turbulence_seed + 1) % 2**32, (turbulence_seed + 2) % 2**32)
    try:
        run_wind = dataclasses.replace(wind, speed_m_s=speed,
                                       from_azimuth_rad=azimuth % (2.0 * math.pi),
                                       seeds=seeds)  # fmt: skip
    except InvalidParameterError as exc:
        name = "wind_speed_m_s" if "speed" in exc.field else "wind_from_azimuth_rad"
        raise InvalidParameterError(f"disturbances.{name}", exc.reason) from exc
    offset = np.array([values[n] for n in OFFSET_COLUMNS], dtype=np.float64)
    return run_vehicle, run_wind, offset


def _nominal_values(vehicle: VehicleParams, wind: WindSpec) -> NDArray[np.float64]:
    nominal = {n: float(getattr(vehicle, n)) for n in VEHICLE_NAMES}
    nominal.update(dict.fromkeys(OFFSET_COLUMNS, 0.0))
    nominal["wind_speed_m_s"] = wind.speed_m_s
    nominal["wind_from_azimuth_rad"] = wind.from_azimuth_rad
    return np.array([nominal[n] for n in DISTURBANCE_NAMES], dtype=np.float64)


def draw_runs(spec: MonteCarloSpec, vehicle: VehicleParams, wind: WindSpec,
              runs: int | None = None) -> RunTable:  # fmt: skip
    """Draw the first ``runs`` runs (default ``spec.runs``) around ``vehicle`` and ``wind``.

    Run k's values are the nominal value plus ``mean + std * z`` with z the k-th row of the
    seeded standard normals; a parameter with no deviation and no offset keeps its nominal value
    bit for bit, so zero disturbances give ``runs`` copies of the nominal flight.
    """
    n = spec.runs if runs is None else runs
    z = np.random.RandomState(spec.seed).standard_normal((n, len(DISTURBANCE_NAMES)))
    d = spec.disturbances
    values = _nominal_values(vehicle, wind) + (d.means() + d.stds() * z)
    base = int(wind.seeds[0])
    if spec.vary_turbulence_seeds:
        seeds = (base + 3 * (np.arange(n, dtype=np.int64) + 1)) % 2**32
    else:
        seeds = np.full(n, base, dtype=np.int64)
    return RunTable(values=values, turbulence_seeds=seeds, vehicle=vehicle, wind=wind)


def band_grid(mission: MissionSpec, vehicle: VehicleParams, options: SimOptions,
              points: int = 500) -> NDArray[np.float64]:  # fmt: skip
    """Common time grid (s) of the SOC and voltage bands, from 0 to the runs' time limit.

    The step is the smallest of 1, 2 or 5 times a power of ten that keeps the grid within
    ``points`` samples, never below the integration step (nor above 100 s). The limit is the
    engine's (``options.max_flight_time_s``, else twice the nominal flight plus two minutes), so
    no run outlives the grid.
    """
    nominal = nominal_duration_s(flight_route(mission, vehicle), vehicle)
    limit = options.max_flight_time_s or 2.0 * nominal + 120.0
    wanted = min(max(limit / max(points - 1, 1), options.dt_s), 100.0)
    step = min(m * 10.0**e for e in range(-3, 6) for m in (1.0, 2.0, 5.0) if m * 10.0**e >= wanted)
    return np.arange(math.floor(limit / step) + 1, dtype=np.float64) * step


@dataclass(frozen=True)
class MonteCarloResult:
    """Runs ``run_index`` of a Monte-Carlo request, flown.

    ``status`` holds the :data:`engine.api.OUTCOMES` codes; ``results`` is (runs,
    len(RESULT_COLUMNS)); ``soc_pct`` and ``voltage_v`` are (runs, len(band_time_s)) float32,
    NaN after a run's end.
    """

    run_index: NDArray[np.int64]
    table: RunTable
    status: NDArray[np.int64]
    results: NDArray[np.float64]
    band_time_s: NDArray[np.float64]
    soc_pct: NDArray[np.float32] = field(repr=False)
    voltage_v: NDArray[np.float32] = field(repr=False)

    def result(self, name: str) -> NDArray[np.float64]:
        """One :data:`RESULT_COLUMNS` figure over the runs."""
        return self.results[:, RESULT_COLUMNS.index(name)]

    @property
    def outcomes(self) -> list[str]:
        """Outcome name of each run."""
        return [OUTCOMES[int(s)] for s in self.status]


def _resample(series: NDArray[np.float64], n_rows: int, grid: NDArray[np.float64],
              column: int) -> NDArray[np.float32]:  # fmt: skip
    t, y = series[:n_rows, _TIME], series[:n_rows, column]
    out = np.full(grid.shape[0], np.nan, dtype=np.float32)
    if n_rows:
        inside = grid <= t[-1]
        out[inside] = np.interp(grid[inside], t, y)
    return out


def run_monte_carlo(mission: MissionSpec, vehicle: VehicleParams, wind: WindSpec,
                    options: SimOptions, spec: MonteCarloSpec, *, start: int = 0,
                    stop: int | None = None, threads: int | None = None,
                    band_time_s: NDArray[np.float64] | None = None,
                    shared: NDArray[np.float64] | None = None,
                    ) -> MonteCarloResult:  # fmt: skip
    """Fly runs ``start`` to ``stop`` (default: all) of ``spec``.

    ``shared`` (float64, at least ``stop - start + 1`` values): progress and cancel as
    :func:`engine.batch.simulate_batch` takes them, run ``start + i`` writing ``shared[1 + i]``;
    once ``shared[0]`` is set, the runs stop with the outcome ``cancelled`` and no further
    batch starts.

    Every run's inputs are checked before the first flies. Runs go through
    :func:`engine.batch.simulate_batch` in chunks whose output fits in 64 MiB; the series are
    sampled at the band grid's step (``options.output_rate_hz`` is replaced, which changes no
    figure) and only SOC and voltage are kept, on ``band_time_s`` (default :func:`band_grid`).
    """
    stop = spec.runs if stop is None else stop
    if not 0 <= start < stop <= spec.runs:
        raise InvalidParameterError("runs", f"range {start}..{stop} is not within 0..{spec.runs}")
    table = draw_runs(spec, vehicle, wind, stop)
    inputs = [table.inputs(k) for k in range(start, stop)]
    grid = band_grid(mission, vehicle, options) if band_time_s is None else band_time_s
    step = float(grid[1] - grid[0]) if grid.shape[0] > 1 else 1.0
    opts = dataclasses.replace(options, output_rate_hz=1.0 / step)
    rows = (grid[-1] + step) / step + 2
    chunk = max(1, int(_CHUNK_BYTES // (rows * len(SERIES_COLUMNS) * 8)))
    # Whole blocks for every thread in each call, so that no thread idles while another
    # flies a call's last block.
    per_round = BATCH_LANES * max(1, threads or os.cpu_count() or 1)
    if chunk > per_round:
        chunk -= chunk % per_round
    elif chunk > BATCH_LANES:
        chunk -= chunk % BATCH_LANES
    n = stop - start
    status = np.empty(n, dtype=np.int64)
    results = np.empty((n, len(RESULT_COLUMNS)))
    soc = np.empty((n, grid.shape[0]), dtype=np.float32)
    volt = np.empty((n, grid.shape[0]), dtype=np.float32)
    for lo in range(0, n, chunk):
        part = inputs[lo : lo + chunk]
        if shared is not None and shared[0] != 0.0:  # cancelled: what is left stays unflown
            status[lo:] = _CANCELLED
            results[lo:] = np.nan
            soc[lo:], volt[lo:] = np.nan, np.nan
            break
        batch = simulate_batch(mission, [p[0] for p in part], [p[1] for p in part], opts,
                               initial_offsets=np.stack([p[2] for p in part]),
                               threads=threads, shared=shared, shared_offset=lo,
                               first_horizon=True)  # fmt: skip
        hi = lo + len(part)
        status[lo:hi] = batch.status
        results[lo:hi] = np.column_stack([getattr(batch, c) for c in RESULT_COLUMNS])
        for i in range(len(part)):
            soc[lo + i] = _resample(batch.series[i], int(batch.n_rows[i]), grid, _SOC)
            volt[lo + i] = _resample(batch.series[i], int(batch.n_rows[i]), grid, _VOLTAGE)
    sub = RunTable(values=table.values[start:stop],
                   turbulence_seeds=table.turbulence_seeds[start:stop], vehicle=vehicle,
                   wind=wind)  # fmt: skip
    return MonteCarloResult(run_index=np.arange(start, stop, dtype=np.int64), table=sub,
                            status=status, results=results, band_time_s=grid, soc_pct=soc,
                            voltage_v=volt)  # fmt: skip

"""mission-energy engine: the quadrotor energy model of Jacewicz et al. (Energies 2022) in numba.

The public surface is this module: the service (``app``) imports the engine only as
``from engine import ...`` (an import-linter contract in pyproject.toml). ``engine.core`` holds
the numba kernels; the modules around it validate, allocate and unpack:

* inputs: :class:`MissionSpec` (``engine.mission``), :class:`VehicleParams`
  (``engine.vehicle``), :class:`WindSpec` (``engine.wind``), :class:`SimOptions`
  (``engine.options``), each with ``to_dict`` / ``from_dict`` (JSON-safe, validating);
* a flight: :func:`simulate` (``engine.api``), :func:`simulate_batch` (``engine.batch``);
* results: :class:`MissionResult` and the one status vocabulary :class:`Outcome`
  (``engine.results``);
* analyses built on flights: feasibility, point of no return, sweeps, Monte-Carlo, segments,
  open-loop replays and fits.

Two functions are exported under a name that does not hide their module:
``engine.feasibility.feasibility`` as :func:`assess_feasibility` and ``engine.sweep.sweep`` as
:func:`sweep_parameter`.
"""

from engine._jit import cache_dir as kernel_cache_dir
from engine.api import LANES, OFFSET_COLUMNS, nominal_duration_s, simulate
from engine.batch import BatchResult, simulate_batch, use_quad
from engine.battery import ShepherdParams, terminal_voltage
from engine.chemistry import CHEMISTRIES, PACK_FIELDS, PackSpec, pack_params
from engine.comparison import (
    align_angle_rad,
    cumulative_trapezoid,
    interpolate,
    rmse,
    theil_inequality,
    wrap_angle_rad,
)
from engine.core.loop import QUAD_LANES
from engine.core.rotor import forward_flight_corrections
from engine.errors import EngineError, InvalidParameterError
from engine.feasibility import Reserve
from engine.feasibility import feasibility as assess_feasibility
from engine.fitting import Fit, effective_samples, linear_fit
from engine.mcstats import SUMMARY_FIGURES, describe, summarize
from engine.mission import MAX_WAYPOINTS, MissionSpec, build_route
from engine.montecarlo import (
    BATCH_LANES,
    DISTURBANCE_NAMES,
    RESULT_COLUMNS,
    Disturbances,
    MonteCarloResult,
    MonteCarloSpec,
    RunTable,
    band_grid,
    draw_runs,
    run_inputs,
    run_monte_carlo,
)
from engine.navigation import flight_route
from engine.noreturn import point_of_no_return
from engine.openloop import (
    OpenLoopResult,
    body_rates_from_euler,
    open_loop_power,
    soc_from_rest_voltage,
)
from engine.options import FAST_OPTIONS, FLIGHT_TIME_CAP_S, SimOptions
from engine.packfit import PackFlight, driven_voltage, fit_pack, pack_of_vehicle, rest_charge_ah
from engine.presets import M690A, M690A_TABLE4, PRESETS
from engine.reference import REFERENCE_MISSIONS, ReferenceMission
from engine.results import SERIES_COLUMNS, MissionResult, Outcome
from engine.scenarios import SCENARIOS, Scenario
from engine.segments import CLASS_NAMES, Segmentation, segment_result, segment_track
from engine.survey import (
    Camera,
    boustrophedon,
    camera_track_spacing_m,
    creeping_line,
    expanding_square,
    fly_patterns,
    parallel_track,
    sector_search,
)
from engine.survey_plan import SurveyPlan
from engine.sweep import DIRECTIONS_DEG, heading_values, sweep_values
from engine.sweep import sweep as sweep_parameter
from engine.vehicle import RAD_S_PER_RPM, AutopilotParams, VehicleParams
from engine.wind import PAPER_TURBULENCE_SEEDS, WindSpec

__all__ = [
    "BATCH_LANES",
    "CHEMISTRIES",
    "CLASS_NAMES",
    "DIRECTIONS_DEG",
    "DISTURBANCE_NAMES",
    "FAST_OPTIONS",
    "FLIGHT_TIME_CAP_S",
    "LANES",
    "M690A",
    "M690A_TABLE4",
    "MAX_WAYPOINTS",
    "OFFSET_COLUMNS",
    "PACK_FIELDS",
    "PAPER_TURBULENCE_SEEDS",
    "PRESETS",
    "QUAD_LANES",
    "RAD_S_PER_RPM",
    "REFERENCE_MISSIONS",
    "RESULT_COLUMNS",
    "SCENARIOS",
    "SERIES_COLUMNS",
    "SUMMARY_FIGURES",
    "AutopilotParams",
    "BatchResult",
    "Camera",
    "Disturbances",
    "EngineError",
    "Fit",
    "InvalidParameterError",
    "MissionResult",
    "MissionSpec",
    "MonteCarloResult",
    "MonteCarloSpec",
    "OpenLoopResult",
    "Outcome",
    "PackFlight",
    "PackSpec",
    "ReferenceMission",
    "Reserve",
    "RunTable",
    "Scenario",
    "Segmentation",
    "ShepherdParams",
    "SimOptions",
    "SurveyPlan",
    "VehicleParams",
    "WindSpec",
    "align_angle_rad",
    "assess_feasibility",
    "band_grid",
    "body_rates_from_euler",
    "boustrophedon",
    "build_route",
    "camera_track_spacing_m",
    "creeping_line",
    "cumulative_trapezoid",
    "describe",
    "draw_runs",
    "driven_voltage",
    "effective_samples",
    "expanding_square",
    "fit_pack",
    "flight_route",
    "fly_patterns",
    "forward_flight_corrections",
    "heading_values",
    "interpolate",
    "kernel_cache_dir",
    "linear_fit",
    "nominal_duration_s",
    "open_loop_power",
    "pack_of_vehicle",
    "pack_params",
    "parallel_track",
    "point_of_no_return",
    "rest_charge_ah",
    "rmse",
    "run_inputs",
    "run_monte_carlo",
    "sector_search",
    "segment_result",
    "segment_track",
    "simulate",
    "simulate_batch",
    "soc_from_rest_voltage",
    "summarize",
    "sweep_parameter",
    "sweep_values",
    "terminal_voltage",
    "theil_inequality",
    "use_quad",
    "wrap_angle_rad",
]

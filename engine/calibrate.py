"""Calibrate the M690A's rotor torque coefficient k_m against the paper's long flight.

The energy of a mission is close to proportional to k_m (the aerodynamic torque dominates the
shaft power), so a secant iteration on k_m converges in a few runs. Run::

    python -m engine.calibrate [--navigation arducopter]

which prints the calibrated value recorded in ``engine.presets.M690A_TORQUE_COEFFICIENT`` (the
preset's own lookahead follower), or the value that would go with another navigation model
(``autopilot.navigation``; docs/navigation.md gives them, the preset keeps its own).
"""

from __future__ import annotations

import argparse
from dataclasses import replace

from engine.api import SimOptions, simulate
from engine.presets import M690A
from engine.reference import LONG_SURVEY, LONG_SURVEY_MEASURED_ENERGY_J
from engine.vehicle import NAVIGATION_MODELS, VehicleParams

__all__ = ["calibrate_torque_coefficient"]


def _energy(vehicle: VehicleParams, k_m: float, options: SimOptions) -> float:
    trial = vehicle.with_changes(torque_coefficient=k_m)
    return simulate(LONG_SURVEY.mission, trial, LONG_SURVEY.wind, options).energy_j


def calibrate_torque_coefficient(vehicle: VehicleParams = M690A, *,
                                 target_j: float = LONG_SURVEY_MEASURED_ENERGY_J,
                                 options: SimOptions | None = None, rtol: float = 1e-6,
                                 max_iter: int = 8) -> tuple[float, float]:  # fmt: skip
    """k_m for which the long survey consumes ``target_j``; returns (k_m, energy_j)."""
    options = options or SimOptions()
    k0 = vehicle.torque_coefficient
    e0 = _energy(vehicle, k0, options)
    k1 = k0 * target_j / e0
    e1 = _energy(vehicle, k1, options)
    for _ in range(max_iter):
        if abs(e1 - target_j) <= rtol * target_j:
            break
        k0, e0, k1 = k1, e1, k1 + (target_j - e1) * (k1 - k0) / (e1 - e0)
        e1 = _energy(vehicle, k1, options)
    return k1, e1


def main(argv: list[str] | None = None) -> None:
    """Print the calibrated k_m (``python -m engine.calibrate --help``)."""
    parser = argparse.ArgumentParser(prog="python -m engine.calibrate", description=__doc__)
    parser.add_argument("--navigation", default=M690A.autopilot.navigation,
                        choices=NAVIGATION_MODELS,
                        help="the M690A's navigation model for the flight")  # fmt: skip
    args = parser.parse_args(argv)
    vehicle = M690A.with_changes(autopilot=replace(M690A.autopilot, navigation=args.navigation))
    k_m, energy = calibrate_torque_coefficient(vehicle)
    print(f"navigation {args.navigation}: torque_coefficient = {k_m:.6e}  ->  "  # noqa: T201
          f"long-survey energy {energy:.1f} J")


if __name__ == "__main__":
    main()

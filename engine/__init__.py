"""mission-energy engine: the quadrotor energy model of Jacewicz et al. (Energies 2022) in numba."""

from engine.errors import EngineError, InvalidParameterError
from engine.mission import MissionSpec, build_route

__all__ = ["EngineError", "InvalidParameterError", "MissionSpec", "build_route"]

"""Simulation: scenarios, the true plant, the harness, results and metrics."""

from .harness import ALLOCATORS, ESTIMATORS, PLANNERS, method_name, simulate
from .metrics import METRIC_UNITS, metrics
from .plant import Plant, actuation_parameters, plant_parameters
from .result import SimulationResult
from .scenario import PlantConfig, Scenario, SensorConfig, ideal_plant, load

__all__ = [
    "ALLOCATORS",
    "ESTIMATORS",
    "METRIC_UNITS",
    "PLANNERS",
    "Plant",
    "PlantConfig",
    "Scenario",
    "SensorConfig",
    "SimulationResult",
    "actuation_parameters",
    "ideal_plant",
    "load",
    "method_name",
    "metrics",
    "plant_parameters",
    "simulate",
]

"""Simulation: scenarios, the plant, the loop assembled from parts, results, metrics, compare."""

from .compare import compare
from .components import (
    ALLOCATORS,
    ESTIMATORS,
    PLANNERS,
    OfflinePlan,
    OnlineHQP,
    PlannedState,
    ReferenceSamples,
    ReferenceSource,
)
from .harness import simulate
from .method import Method, build_method, method_name, nominal_model
from .metrics import METRIC_UNITS, metrics
from .observer import Observer, Period
from .plant import Plant, actuation_parameters, plant_parameters
from .result import SimulationResult
from .scenario import PlantConfig, Scenario, SensorConfig, ideal_plant, load
from .status import RunHealth

__all__ = [
    "ALLOCATORS",
    "ESTIMATORS",
    "METRIC_UNITS",
    "PLANNERS",
    "Method",
    "Observer",
    "OfflinePlan",
    "OnlineHQP",
    "Period",
    "PlannedState",
    "Plant",
    "PlantConfig",
    "ReferenceSamples",
    "ReferenceSource",
    "RunHealth",
    "Scenario",
    "SensorConfig",
    "SimulationResult",
    "actuation_parameters",
    "build_method",
    "compare",
    "ideal_plant",
    "load",
    "method_name",
    "metrics",
    "nominal_model",
    "plant_parameters",
    "simulate",
]

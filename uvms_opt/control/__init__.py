"""Control: the controller contract, the law (20) with IDC and fuzzy, the H∞-EKF baseline."""

from .base import Controller, ControlOutput, Reference
from .config import CONTROLLERS, ControllerConfig, build_controller
from .errors import TrackingErrors, tracking_errors
from .fuzzy import FuzzyCompensator, mamdani_centroid, mamdani_centroids
from .hinf import HInfinityController, HInfinityDesign, hinf_riccati, riccati_residual
from .idc import InertialDelayControl
from .tracking import TrackingController, TrackingGains

__all__ = [
    "CONTROLLERS",
    "ControlOutput",
    "Controller",
    "ControllerConfig",
    "FuzzyCompensator",
    "HInfinityController",
    "HInfinityDesign",
    "InertialDelayControl",
    "Reference",
    "TrackingController",
    "TrackingErrors",
    "TrackingGains",
    "build_controller",
    "hinf_riccati",
    "mamdani_centroid",
    "mamdani_centroids",
    "riccati_residual",
    "tracking_errors",
]

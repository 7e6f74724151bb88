"""The physical model of the UVMS: parameters, kinematics, dynamics, actuation, currents."""

from .coordinates import actuator_names, coordinate_names, velocity_names
from .currents import ConstantCurrent, CurrentModel, NoCurrent, SinusoidalCurrent, paper_current
from .integration import PeriodResult, integrate_period
from .parameters import UVMSParameters, load_parameters
from .thrusters import ThrusterModel, thruster_matrix
from .uvms import ModelOptions, UVMSModel, load_model

__all__ = [
    "ConstantCurrent",
    "CurrentModel",
    "ModelOptions",
    "NoCurrent",
    "PeriodResult",
    "SinusoidalCurrent",
    "ThrusterModel",
    "UVMSModel",
    "UVMSParameters",
    "actuator_names",
    "coordinate_names",
    "integrate_period",
    "load_model",
    "load_parameters",
    "paper_current",
    "thruster_matrix",
    "velocity_names",
]

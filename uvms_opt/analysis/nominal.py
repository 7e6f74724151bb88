"""What the report's analyses share: the nominal model of a scenario, the controllers analysed."""

from __future__ import annotations

from ..control.config import CONTROLLERS
from ..exceptions import ParameterError
from ..model.uvms import UVMSModel
from ..sim.plant import actuation_parameters
from ..sim.scenario import Scenario

__all__ = ["IDC_CONTROLLERS", "check_controller", "nominal_model"]

IDC_CONTROLLERS = ("proposed", "idc")
"""The controllers the stability and bandwidth analyses take (law (20) with IDC)."""


def nominal_model(scenario: Scenario) -> UVMSModel:
    """The controller's model of ``scenario``: nominal parameters, the plant's actuators."""
    return UVMSModel(actuation_parameters(scenario.parameters, scenario.plant))


def check_controller(controller: str) -> None:
    """``controller`` is one of :data:`IDC_CONTROLLERS`, else a ParameterError naming it."""
    if controller not in IDC_CONTROLLERS:
        raise ParameterError(
            "controller",
            f"the report analyses IDC: expected one of {list(IDC_CONTROLLERS)}"
            f" of {list(CONTROLLERS)}, got {controller!r}",
        )

"""Controller settings from the scenario file (``[controller]``) and the controllers by name.

The paper gives no values for k1, k2, K_E, T, ρ_max, ε or the fuzzy scales;
the shipped scenarios hold the ones chosen in ``docs/model.md`` §9.
:data:`CONTROLLERS` holds the controllers a scenario, the CLI or
:func:`uvms_opt.sim.build_method` choose by name (``uvms-opt simulate --help``
lists them); a user's own registers there.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..exceptions import ParameterError
from ..model.uvms import UVMSModel
from ..registry import Registry
from ..validation import choice, number, table, vector
from .base import Controller
from .fuzzy import FuzzyCompensator
from .hinf import HInfinityController, HInfinityDesign
from .idc import InertialDelayControl
from .tracking import EE_LAWS, TrackingController, TrackingGains

__all__ = ["CONTROLLERS", "ControllerConfig", "ControllerFactory", "build_controller"]

ControllerFactory = Callable[[UVMSModel, "ControllerConfig", float], Controller]
"""``factory(model, config, dt)``: the controller on the nominal ``model`` with the
scenario's gains ``config`` at the control period ``dt`` [s]."""

CONTROLLERS: Registry[ControllerFactory] = Registry("controller")
"""The controllers by name (:class:`~uvms_opt.registry.Registry` of
:data:`ControllerFactory`); an entry's ``needs`` says what it needs from the
estimator (``"disturbance estimate"``: a lumped-disturbance state)."""


@dataclass(frozen=True, eq=False)
class ControllerConfig:
    """Gains of every controller of a scenario (docs/model.md §9).

    Attributes
    ----------
    gains
        k1, k2 (shared by the proposed law and the H∞ baseline), K_E and the
        end-effector law (``ee_scaling``, ``ee_law``: the tracking law's only;
        the H∞ law (42) has no end-effector term and ignores them).
    T
        IDC time constant [s].
    fuzzy
        The fuzzy compensator (ρ_max, scales, ε).
    hinf
        The H∞ weights and γ.
    """

    gains: TrackingGains
    T: float
    fuzzy: FuzzyCompensator
    hinf: HInfinityDesign

    @classmethod
    def from_scenario(cls, scenario: Mapping[str, Any], n_dof: int = 9) -> ControllerConfig:
        """Validated settings from the ``[controller]`` table of a scenario."""
        p = "controller"
        c = table(scenario, p)
        gains = TrackingGains.make(
            vector(c, "k1", n_dof, 0.0, 1e4, p),
            vector(c, "k2", n_dof, 0.0, 1e3, p),
            vector(c, "k_E", 6, 0.0, 1e4, p),
            choice(c, "ee_scaling", ("operational", "constant"), p),
            n_dof,
            choice(c, "ee_law", EE_LAWS, p),
        )
        f = table(c, "fuzzy", p)
        fp = f"{p}.fuzzy"
        try:  # pairs: Table 2's by default (3 joints); another arm gives its own
            fuzzy = FuzzyCompensator(
                vector(f, "rho_max", n_dof, 0.0, 10.0, fp),
                vector(f, "scales", n_dof, 1e-9, 1e3, fp),
                vector(f, "epsilon", n_dof, -1e3, 1e3, fp),
                pairs=f.get("pairs"),
            )
        except ParameterError as exc:  # the compensator's own checks: the scenario's field
            raise ParameterError(f"{fp}.{exc.field}", exc.message) from None
        h = table(c, "hinf", p)
        hp = f"{p}.hinf"
        r = number(h, "r", 1e-9, 1e9, hp)
        hinf = HInfinityDesign(
            q_e=number(h, "q_e", 0.0, 1e9, hp),
            q_edot=number(h, "q_edot", 0.0, 1e9, hp),
            r=r,
            gamma=number(h, "gamma", 0.0, 1e9, hp),
        )
        if hinf.gamma**2 <= r:
            raise ParameterError(f"{hp}.gamma", f"must exceed sqrt(r) = {np.sqrt(r):.6g}")
        return cls(gains, number(c, "T", 1e-4, 100.0, p), fuzzy, hinf)


@CONTROLLERS.register("proposed")
def _proposed(model: UVMSModel, config: ControllerConfig, dt: float) -> Controller:
    """Law (20) + IDC (24)-(28) + fuzzy compensator (30)-(31): the paper's method."""
    idc = InertialDelayControl(config.T, dt, model.n_dof)
    return TrackingController(model, config.gains, dt, idc, config.fuzzy)


@CONTROLLERS.register("idc")
def _idc_only(model: UVMSModel, config: ControllerConfig, dt: float) -> Controller:
    """Law (20) + IDC, no fuzzy compensation (ablation)."""
    idc = InertialDelayControl(config.T, dt, model.n_dof)
    return TrackingController(model, config.gains, dt, idc, None)


@CONTROLLERS.register("ctc")
def _computed_torque(model: UVMSModel, config: ControllerConfig, dt: float) -> Controller:
    """Law (20) alone with no disturbance estimate (computed torque; ablation)."""
    return TrackingController(model, config.gains, dt, None, None)


@CONTROLLERS.register("hinf_ekf", needs=("disturbance estimate",))
def _hinf_ekf(model: UVMSModel, config: ControllerConfig, dt: float) -> Controller:
    """The H-infinity baseline (42), on the augmented EKF's disturbance estimate."""
    g = config.gains
    return HInfinityController(model, g.k1, g.k2, config.hinf, dt)


def build_controller(
    name: str, model: UVMSModel, config: ControllerConfig, dt: float
) -> Controller:
    """The controller ``name`` of :data:`CONTROLLERS` on the nominal ``model``.

    An unknown name raises :class:`~uvms_opt.exceptions.ParameterError`
    (field ``controller``) listing the known ones.
    """
    return CONTROLLERS[name].factory(model, config, dt)

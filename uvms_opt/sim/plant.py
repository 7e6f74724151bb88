"""The true plant of a run (docs/model.md §11): what the controller's nominal model does not know.

Perturbed inertia and hydrodynamics, the payload at the end-effector, the
ocean current, thruster lag and efficiency and the actuator bounds, integrated
by :func:`~uvms_opt.model.integration.integrate_period` with the command held
over each control period.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from ..allocation.faults import Fault
from ..model.currents import CurrentModel, NoCurrent, varied_paper_current
from ..model.integration import _integrate_period_kernel, integrate_period
from ..model.parameters import UVMSParameters
from ..model.uvms import UVMSModel
from .scenario import PlantConfig

__all__ = ["Plant", "actuation_parameters", "plant_current", "plant_parameters"]


def actuation_parameters(params: UVMSParameters, config: PlantConfig) -> UVMSParameters:
    """``params`` with the scenario's thruster lag, efficiency and actuator bounds."""
    thrusters = replace(
        params.thrusters,
        max_thrust=config.max_thrust,
        time_constant=config.time_constant,
        efficiency=config.efficiency,
    )
    manipulator = replace(params.manipulator, max_torque=config.max_torque)
    return replace(params, thrusters=thrusters, manipulator=manipulator)


def plant_parameters(
    nominal: UVMSParameters, config: PlantConfig, rng: np.random.Generator
) -> UVMSParameters:
    """The true plant's parameters: uncertainty, payload and actuation of ``config``.

    The random-sign uncertainty draws from ``rng`` (the run's generator); the
    ``"group"`` mode takes each group's signed error from the table.
    """
    params = actuation_parameters(nominal, config)
    if config.uncertainty_mode == "group":
        params = params.perturbed(config.uncertainty, None, config.uncertainty_groups or {})
    elif config.uncertainty > 0.0:
        signs = rng if config.uncertainty_mode == "random" else None
        params = params.perturbed(config.uncertainty, signs)
    if config.payload_mass > 0.0 or config.payload_net_weight != 0.0:
        params = params.with_payload(config.payload_mass, config.payload_net_weight)
    return params


def plant_current(config: PlantConfig) -> CurrentModel:
    """The current of ``config``: none, (38), or (38) varied (scale, phases, heading)."""
    if config.current != "paper":
        return NoCurrent()
    return varied_paper_current(
        config.current_scale, config.current_phase_deg, config.current_heading_deg
    )


class Plant:
    """The true UVMS, advanced one control period at a time.

    Parameters
    ----------
    model
        The true model (see :func:`plant_parameters`).
    current
        The ocean current.
    period
        Control period [s].
    substeps
        RK4 steps per period.
    xi, zeta
        Initial state (6+n,).
    fault
        From ``fault.start`` the actuator's command is replaced by
        ``fault.value`` (a stuck or dead actuator), or None.

    Attributes
    ----------
    xi, zeta
        The state now.
    thrust
        Delivered thruster forces now (5,) [N].
    f_td
        Delivered F_td now (5+n,) [N, N·m].
    """

    def __init__(
        self,
        model: UVMSModel,
        current: CurrentModel,
        period: float,
        substeps: int,
        xi: np.ndarray,
        zeta: np.ndarray,
        fault: Fault | None = None,
    ) -> None:
        self.model = model
        self.fault = fault
        self.current = current
        self.period = float(period)
        self.substeps = int(substeps)
        self.xi = np.array(xi, dtype=float)
        self.zeta = np.array(zeta, dtype=float)
        self.thrust = np.zeros(model.thrusters.n_thrusters)
        self.f_td = np.zeros(model.thrusters.n_inputs)
        self._shape = (model.n_dof,)
        self._kernel: tuple[CurrentModel, np.ndarray, tuple[Any, ...]] | None = None

    def _kernel_args(self) -> tuple[np.ndarray, tuple[Any, ...]] | None:
        """The current's coefficients and the model's packed arrays, built once per current.

        None when the current has no coefficients (the Python integration).
        """
        if self._kernel is None or self._kernel[0] is not self.current:
            coefficients = self.current.coefficients()
            if coefficients is None:
                return None
            coefficients = np.ascontiguousarray(coefficients, dtype=float)
            if coefficients.shape not in ((3, 3), (4, 3)) or not (
                0.0 < self.period < math.inf and self.substeps >= 1
            ):
                return None  # integrate_period reports it
            th, a = self.model.thrusters, self.model._a
            args = (
                th.B, th.lower, th.upper, float(th.time_constant), float(th.efficiency),
                a.mount_rotation, a.mount_position, a.dh, a.I_rb, a.I_a, a.I_total,
                a.restoring, a.D_quadratic, a.D_lift, a.link_hydro, a.rho, a.strips,
            )  # fmt: skip
            self._kernel = (self.current, coefficients, args)
        return self._kernel[1], self._kernel[2]

    @classmethod
    def from_config(
        cls,
        nominal: UVMSParameters,
        config: PlantConfig,
        period: float,
        rng: np.random.Generator,
        xi: np.ndarray,
        zeta: np.ndarray,
    ) -> Plant:
        """The plant of a scenario's ``[plant]`` table."""
        model = UVMSModel(plant_parameters(nominal, config, rng))
        current = plant_current(config)
        return cls(model, current, period, config.substeps, xi, zeta, config.fault)

    def step(self, t: float, f_command: np.ndarray) -> None:
        """Advance from t over one period with the actuator command F_td,cmd (5+n,) held."""
        if self.fault is not None and self.fault.active(t):
            f_command = np.array(f_command, dtype=float)
            f_command[self.fault.actuator] = self.fault.value
        kernel = self._kernel_args()
        if (
            kernel is not None
            and type(f_command) is np.ndarray
            and f_command.dtype == np.float64
            and f_command.shape == self.f_td.shape
            and f_command.flags.c_contiguous
            and self.xi.shape == self.zeta.shape == self._shape
            and self.thrust.shape == (5,)
        ):  # what integrate_period would check, on the plant's own state: call its kernel
            self.xi, self.zeta, self.thrust, self.f_td = _integrate_period_kernel(
                float(t), self.xi, self.zeta, self.thrust, f_command, self.period,
                self.substeps, kernel[0], *kernel[1],
            )  # fmt: skip
            return
        r = integrate_period(
            self.model, t, self.xi, self.zeta, self.thrust, f_command, self.period,
            self.substeps, self.current,
        )  # fmt: skip
        self.xi, self.zeta, self.thrust, self.f_td = r.xi, r.zeta, r.thrust, r.f_td

    def acceleration(self, t: float) -> np.ndarray:
        """ζ̇ (6+n,) of the plant now, with the delivered forces and the current at t."""
        tau = self.model.thrusters.B @ self.f_td
        c = self.current
        return self.model.forward_dynamics(
            self.xi, self.zeta, tau, c.velocity(t), c.acceleration(t)
        )

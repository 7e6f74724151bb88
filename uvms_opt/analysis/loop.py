r"""The whole sampled closed loop, linearized numerically along a simulated run.

One control period of the harness (:func:`uvms_opt.sim.simulate`) maps the
loop's state at t_k, just before the measurement, to its state at t_{k+1}:

=============  =======  ====================================================
block          size     what
=============  =======  ====================================================
``xi``         6+n      plant configuration ξ(t_k) [m, rad]
``zeta``       6+n      plant velocity ζ(t_k) [m/s, rad/s]
``thrust``     5        delivered thruster forces (the lag's state) [N]
``x_hat``      N        EKF estimate X̂_{k−1} = [ξ̂; ζ̂(; d̂)] of the last period
``x_prev``     2(6+n)   without EKF, with IDC: the true [ξ; ζ] at t_{k−1}
``tau``        6+n      generalized force τ_{k−1} applied over the last period
``delta_hat``  6+n      IDC estimate δ̂_{k−1} (only with IDC)
=============  =======  ====================================================

The map :math:`s_{k+1} = F_k(s_k)`: measure :math:`z_k = ξ_k + n_k` (the
run's noise sample :math:`n_k` held fixed); EKF prediction of X̂_{k−1} over the
period with τ_{k−1} (its RK4 mean) and correction with z_k; the controller
(law (20), IDC with its previous sample ξ̂_{k−1}, ζ̂_{k−1} and δ̂_{k−1}, fuzzy);
allocation; the true plant over [t_k, t_{k+1}] (RK4 substeps, thruster lag,
current). It is the harness's period except for one thing: **the EKF gain is
frozen** at the steady-state gain of the filter linearized at the point
(:func:`uvms_opt.analysis.estimator.ekf_linearization`) and its covariance is
not a state (the run's own P is close to it after the first seconds; a gain
that moves with P would add 18² states for no change of the mean's local
dynamics). The planned reference is an input (it does not depend on the
state: the closed-form plan runs on the planned state).

The Jacobian :math:`A_k = ∂F_k/∂s` is taken by central differences with
steps ``h_j = rel_step · scale_j`` (scale 1 for lengths, angles and
velocities, 10 for forces [N, N·m]); the linearization is checked against the
nonlinear step (:func:`finite_difference_check`). :math:`ρ(A_k) < 1` means the
frozen loop at t_k is locally contracting; along a time-varying trajectory it
is the usual frozen-time indicator, not a proof of stability. Only the
pseudo-inverse allocator is supported (a QP's active set makes F piecewise).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..control.base import Reference
from ..control.tracking import TrackingController
from ..estimation.base import StateEstimate
from ..estimation.ekf import ExtendedKalmanFilter
from ..exceptions import ParameterError
from ..model.integration import integrate_period
from ..planning.planner import COORDINATES, VELOCITIES
from ..sim.components import OfflinePlan, build_estimator
from ..sim.method import Method, build_method
from ..sim.result import SimulationResult
from ..sim.scenario import Scenario
from .estimator import EstimatorLinearization, ekf_linearization
from .loop_points import LoopLinearization, LoopPoint, OperatingPoints

__all__ = [
    "LoopLinearization",
    "LoopPoint",
    "OperatingPoints",
    "SampledLoop",
    "finite_difference_check",
]

_FORCE_SCALE = 10.0  # [N, N·m] per unit of relative step


class SampledLoop:
    """The harness's control period as a map of the loop state (module docstring).

    Built from the same assembly as the run (:func:`uvms_opt.sim.build_method`):
    the same plant, nominal model, plan, reference samples, controller and
    allocator, and an EKF of the same registry entry.

    Parameters
    ----------
    scenario
        The scenario (plant, gains, sensors, plan).
    planner, controller
        Components by name, as :func:`uvms_opt.sim.simulate` takes them; the
        planner one planned before the run (allocator: the pseudo-inverse only).
    estimator
        ``"ekf"`` or ``"exact"`` (no estimator block: the controller sees the
        true state).

    Attributes
    ----------
    method
        The assembled method (never run: its parts are the map's).
    """

    def __init__(
        self,
        scenario: Scenario,
        planner: str = "c1",
        controller: str = "proposed",
        estimator: str = "ekf",
    ) -> None:
        if estimator not in ("ekf", "exact"):
            raise ParameterError(
                "estimator", f"expected one of ['ekf', 'exact'], got {estimator!r}"
            )
        self.scenario = scenario
        self.dt = scenario.dt
        self.method: Method = build_method(
            scenario, planner, controller, "pinv", estimator, warm=False
        )
        method = self.method
        if not isinstance(method.source, OfflinePlan):
            raise ParameterError(
                "planner", f"the sampled loop needs a plan made before the run, not {planner!r}"
            )
        self.model = method.model
        self.plant = method.plant
        self.allocator = method.allocator
        self.controller = method.controller
        self.plan = method.source.plan
        self.samples = method.samples
        self._controller = controller
        self._estimator = estimator
        xi0 = self.plant.xi.copy()
        self.ekf: ExtendedKalmanFilter | None = self._new_ekf(xi0)
        self.idc = self.controller.idc if isinstance(self.controller, TrackingController) else None
        self._no_delta = np.zeros(self.model.n_dof)
        m = self.model.n_dof
        sizes = [("xi", m), ("zeta", m), ("thrust", self.model.thrusters.n_thrusters)]
        if self.ekf is not None:
            sizes.append(("x_hat", self.ekf.n_states))
        elif self.idc is not None:
            sizes.append(("x_prev", 2 * m))
        sizes.append(("tau", m))
        if self.idc is not None:
            sizes.append(("delta_hat", m))
        self.blocks: dict[str, slice] = {}
        start = 0
        for name, size in sizes:
            self.blocks[name] = slice(start, start + size)
            start += size
        self.n_states = start
        """Size n_s of the loop state."""

    def _new_ekf(self, xi0: np.ndarray) -> ExtendedKalmanFilter | None:
        """The run's estimator (registry entry, R from the sensor σ floored), started at ξ0."""
        needs = tuple(getattr(self.controller, "needs", ()))
        est = build_estimator(
            self._estimator, self.model, self.scenario, self._controller, needs, xi0
        )
        if est is not None and not isinstance(est, ExtendedKalmanFilter):
            raise ParameterError("estimator", "the sampled loop linearizes an EKF only")
        return est

    # ---------------------------------------------------------------- layout
    @property
    def labels(self) -> tuple[str, ...]:
        """Names of the loop states (n_s,)."""
        m = self.model.n_dof
        coords = COORDINATES if m == len(COORDINATES) else tuple(f"c{i}" for i in range(m))
        vels = VELOCITIES if m == len(VELOCITIES) else tuple(f"v{i}" for i in range(m))
        out: list[str] = [f"xi.{c}" for c in coords] + [f"zeta.{v}" for v in vels]
        out += [f"thrust.T{i + 1}" for i in range(self.model.thrusters.n_thrusters)]
        if self.ekf is not None:
            out += [f"x_hat.xi.{c}" for c in coords] + [f"x_hat.zeta.{v}" for v in vels]
            out += [f"x_hat.d.{coords[i]}" for i in self.ekf.disturbance_channels]
        elif self.idc is not None:
            out += [f"x_prev.xi.{c}" for c in coords] + [f"x_prev.zeta.{v}" for v in vels]
        out += [f"tau.{c}" for c in coords]
        if self.idc is not None:
            out += [f"delta_hat.{c}" for c in coords]
        return tuple(out)

    def scales(self) -> np.ndarray:
        """Scale of each state for the difference steps (n_s,): 1, or 10 for forces."""
        s = np.ones(self.n_states)
        for name in ("thrust", "tau", "delta_hat"):
            if name in self.blocks:
                s[self.blocks[name]] = _FORCE_SCALE
        if self.ekf is not None and self.ekf.n_states > 2 * self.model.n_dof:
            x = self.blocks["x_hat"]
            s[x.start + 2 * self.model.n_dof : x.stop] = _FORCE_SCALE
        return s

    def operating_points(self, result: SimulationResult) -> OperatingPoints:
        """The loop states s_k of a harness run of the same scenario and its noise samples.

        Rows k = 1 … N−2 (s_0 has no previous period); row i is sample k = i + 1.
        """
        if not result.completed:
            raise ParameterError("result", f"the run did not finish: {result.message}")
        n = result.time.shape[0] - 1
        if n < 2:
            raise ParameterError("result", "needs at least 3 samples")
        b = self.blocks
        m = self.model.n_dof
        k = np.arange(1, n)
        S = np.empty((k.size, self.n_states))
        S[:, b["xi"]] = result.xi[k]
        S[:, b["zeta"]] = result.zeta[k]
        S[:, b["thrust"]] = result.f_delivered[k, : self.model.thrusters.n_thrusters]
        if self.ekf is not None:
            x = np.hstack([result.xi_hat[k - 1], result.zeta_hat[k - 1]])
            if self.ekf.n_states > 2 * m:  # d̂ taken as the controller's δ̂ on its channels
                x = np.hstack([x, result.delta_hat[k - 1][:, self.ekf.disturbance_channels]])
            S[:, b["x_hat"]] = x
        elif self.idc is not None:
            S[:, b["x_prev"]] = np.hstack([result.xi[k - 1], result.zeta[k - 1]])
        S[:, b["tau"]] = result.tau_applied[k - 1]
        if self.idc is not None:
            S[:, b["delta_hat"]] = result.delta_hat[k - 1]
        noise = np.nan_to_num(result.measurement[k] - result.xi[k])
        return OperatingPoints(k, result.time[k].copy(), S, noise, "harness run")

    def mean_run(self, duration: float | None = None) -> OperatingPoints:
        """The loop run by itself with the sensor noise at its mean (σ = 0 in the draw only).

        The same period as the harness (the EKF with its own, moving gain and
        R from the sensor σ; the controller; the allocator; the plant), with
        z_k = ξ_k + mean: the trajectory about which the noise is an input.
        """
        m = self.model.n_dof
        n = self.plan.time.shape[0]
        if duration is not None:
            n = min(n, round(duration / self.dt) + 1)
        plant = self.method.new_plant()
        bias = np.asarray(self.scenario.sensors.noise.mean, dtype=float)
        ekf = self._new_ekf(plant.xi + bias) if self.ekf is not None else None
        self.controller.reset()
        b = self.blocks
        S = np.empty((max(n - 2, 0), self.n_states))
        tau_prev = np.zeros(m)
        x_prev = np.zeros(0)
        for k in range(n - 1):
            t = float(self.plan.time[k])
            if k >= 1:
                row = S[k - 1]
                row[b["xi"]], row[b["zeta"]], row[b["thrust"]] = plant.xi, plant.zeta, plant.thrust
                if "x_hat" in b:
                    row[b["x_hat"]] = x_prev
                if "x_prev" in b:
                    row[b["x_prev"]] = x_prev
                row[b["tau"]] = tau_prev
                if self.idc is not None:
                    row[b["delta_hat"]] = self.idc.delta_hat
            z = plant.xi + bias
            if ekf is None:
                estimate = StateEstimate(plant.xi.copy(), plant.zeta.copy())
                x_prev = np.concatenate([plant.xi, plant.zeta])
            else:
                estimate = ekf.correct(z) if k == 0 else ekf.step(z, tau_prev)
                x_prev = ekf.state
            out = self.controller.compute(t, estimate, self._reference(k), tau_prev)
            alloc = self.allocator.allocate(out.u_c, t)
            tau_prev = alloc.tau
            plant.step(t, alloc.f_td)
            if not (np.isfinite(plant.xi).all() and np.isfinite(plant.zeta).all()):
                raise ParameterError("scenario", f"the noise-free loop diverged at t = {t:.2f} s")
        k_idx = np.arange(1, n - 1)
        noise = np.tile(bias, (k_idx.size, 1))
        return OperatingPoints(k_idx, self.plan.time[k_idx].copy(), S, noise, "noise-free run")

    # ---------------------------------------------------------------- the map
    def _reference(self, k: int) -> Reference:
        p = self.plan
        t = float(p.time[k])
        return self.samples.reference(k, self.method.source.reference(k, t, self._no_delta))

    def _ekf_rk4(self, x: np.ndarray, tau: np.ndarray) -> np.ndarray:
        if self.ekf is None:
            raise ParameterError("estimator", "the loop has no EKF")
        f = self.ekf.state_derivative
        h = self.dt
        k1 = f(x, tau)
        if self.ekf.prediction.value == "euler":
            return x + h * k1
        k2 = f(x + 0.5 * h * k1, tau)
        k3 = f(x + 0.5 * h * k2, tau)
        k4 = f(x + h * k3, tau)
        return x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)

    def step(
        self, k: int, s: np.ndarray, noise: np.ndarray, gain: np.ndarray | None = None
    ) -> np.ndarray:
        """F_k(s): the loop state at t_{k+1} from s at t_k (module docstring).

        Parameters
        ----------
        k
            Sample index (the reference and the time t_k = k Δt).
        s
            Loop state s_k (n_s,).
        noise
            Measurement noise n_k (6+n,) [m, rad].
        gain
            Frozen EKF gain K (N, 6+n); needed with the EKF.
        """
        b = self.blocks
        m = self.model.n_dof
        t = float(self.plan.time[k])
        xi, zeta, thrust = s[b["xi"]], s[b["zeta"]], s[b["thrust"]]
        tau_prev = s[b["tau"]].copy()
        out = np.empty(self.n_states)
        # --- estimate
        if self.ekf is not None:
            if gain is None:
                raise ParameterError("gain", "the EKF's frozen gain is needed")
            x_prev = s[b["x_hat"]]
            x_pred = self._ekf_rk4(x_prev, tau_prev)
            x_hat = x_pred + gain @ (xi + noise - x_pred[:m])
            d_hat = None
            if self.ekf.n_states > 2 * m:
                d_hat = np.zeros(m)
                d_hat[self.ekf.disturbance_channels] = x_hat[2 * m :]
            estimate = StateEstimate(x_hat[:m].copy(), x_hat[m : 2 * m].copy(), disturbance=d_hat)
            prev_xi, prev_zeta = x_prev[:m], x_prev[m : 2 * m]
            out[b["x_hat"]] = x_hat
        else:
            estimate = StateEstimate(xi.copy(), zeta.copy())
            if self.idc is not None:
                x_prev = s[b["x_prev"]]
                prev_xi, prev_zeta = x_prev[:m], x_prev[m:]
                out[b["x_prev"]] = np.concatenate([xi, zeta])
        # --- IDC memory: the previous sample and δ̂_{k−1}
        if self.idc is not None:
            self.idc.reset()
            self.idc.update(
                self.model.mass_matrix(prev_xi), prev_zeta,
                self.model.bias_forces(prev_xi, prev_zeta), tau_prev,
            )  # fmt: skip
            self.idc.delta_hat = s[b["delta_hat"]].copy()
        ctrl_out = self.controller.compute(t, estimate, self._reference(k), tau_prev)
        alloc = self.allocator.allocate(ctrl_out.u_c, t)
        pl = self.plant
        r = integrate_period(
            pl.model, t, xi, zeta, thrust, alloc.f_td, self.dt, pl.substeps, pl.current
        )
        out[b["xi"]], out[b["zeta"]], out[b["thrust"]] = r.xi, r.zeta, r.thrust
        out[b["tau"]] = alloc.tau
        if self.idc is not None:
            out[b["delta_hat"]] = ctrl_out.delta_hat
        return out

    # ---------------------------------------------------------------- linearization
    def frozen_estimator(self, s: np.ndarray) -> EstimatorLinearization | None:
        """The EKF linearized at the state's X̂_{k−1} and τ_{k−1} (None for the exact state)."""
        if self.ekf is None:
            return None
        b = self.blocks
        return ekf_linearization(self.ekf, s[b["x_hat"]], s[b["tau"]])

    def jacobian(
        self,
        k: int,
        s: np.ndarray,
        noise: np.ndarray,
        gain: np.ndarray | None,
        rel_step: float = 1e-6,
    ) -> np.ndarray:
        """∂F_k/∂s (n_s, n_s) by central differences (2 n_s steps)."""
        h = rel_step * self.scales()
        A = np.empty((self.n_states, self.n_states))
        for j in range(self.n_states):
            sp, sm = s.copy(), s.copy()
            sp[j] += h[j]
            sm[j] -= h[j]
            A[:, j] = (self.step(k, sp, noise, gain) - self.step(k, sm, noise, gain)) / (2 * h[j])
        return A

    def linearize(self, points: OperatingPoints, i: int, rel_step: float = 1e-6) -> LoopPoint:
        """The loop linearized at row ``i`` of ``points`` (sample k = ``points.k[i]``)."""
        k = int(points.k[i])
        s, noise = points.states[i], points.noise[i]
        est = self.frozen_estimator(s)
        gain = None if est is None else est.gain
        A = self.jacobian(k, s, noise, gain, rel_step)
        w = np.linalg.eigvals(A)
        w = w[np.argsort(-np.abs(w), kind="stable")]
        return LoopPoint(k, float(self.plan.time[k]), s.copy(), noise.copy(), A, w, est)

    def linearize_along(
        self,
        points: OperatingPoints,
        n_points: int = 20,
        rows: Sequence[int] | None = None,
        rel_step: float = 1e-6,
    ) -> LoopLinearization:
        """:meth:`linearize` at ``rows`` of ``points``, or at ``n_points`` spread evenly."""
        if rows is None:
            if n_points < 1:
                raise ParameterError("n_points", f"must be >= 1, got {n_points}")
            last = points.k.size - 1
            rows = np.unique(np.linspace(0, last, n_points).round().astype(int)).tolist()
        pts = tuple(self.linearize(points, int(i), rel_step) for i in rows)
        return LoopLinearization(self.labels, pts, points.source)


def finite_difference_check(
    loop: SampledLoop, point: LoopPoint, epsilon: float = 1e-4, seed: int = 0
) -> float:
    """‖F(s + εd) − F(s) − A εd‖ / ‖A εd‖ for a random direction d (scaled per state).

    A linearization right to first order gives a value of order ε (the
    second-order remainder over the first-order term): halving ε halves it.
    """
    gain = None if point.estimator is None else point.estimator.gain
    rng = np.random.default_rng(seed)
    d = rng.standard_normal(loop.n_states) * loop.scales() * epsilon
    f0 = loop.step(point.k, point.state, point.noise, gain)
    f1 = loop.step(point.k, point.state + d, point.noise, gain)
    lin = point.A @ d
    return float(np.linalg.norm(f1 - f0 - lin) / np.linalg.norm(lin))

"""Hot paths of the model: forward kinematics + J, M, bias forces, forward dynamics.

Run: ``python benchmarks/bench_model.py`` (pins itself to one core; writes
``benchmarks/results/model.json`` and ``.md``). Target (issue 2): forward
dynamics ≤ 40 µs median.
"""

import sys
from pathlib import Path

import numpy as np

import uvms_opt
from uvms_opt.bench import pin_to_one_core, save_results, time_callable
from uvms_opt.model.currents import paper_current
from uvms_opt.model.integration import rk4_step

TARGET_FD_US = 40.0


def main() -> int:
    pinned = pin_to_one_core()
    model = uvms_opt.load_model()
    rng = np.random.default_rng(1)
    xi, _ = model.initial_state()
    xi = xi + rng.normal(size=9) * 0.1
    zeta = rng.normal(size=9) * 0.2
    tau = rng.normal(size=9) * 10
    current = paper_current()
    v_c, a_c = current.velocity(3.0), current.acceleration(3.0)
    cases = [
        ("forward_kinematics + jacobian", lambda: model.pose_and_jacobian(xi)),
        ("mass_matrix", lambda: model.mass_matrix(xi)),
        ("bias_forces (current on)", lambda: model.bias_forces(xi, zeta, v_c, a_c)),
        ("forward_dynamics (current on)", lambda: model.forward_dynamics(xi, zeta, tau, v_c, a_c)),
        ("inverse_dynamics (current on)", lambda: model.inverse_dynamics(xi, zeta, tau, v_c, a_c)),
        (
            "rk4_step (4 forward dynamics)",
            lambda: rk4_step(model, 3.0, xi, zeta, tau, 0.005, current),
        ),
    ]
    timings = []
    for name, fn in cases:
        t = time_callable(name, fn)
        timings.append(t)
        print(f"{name:34s} median {t.median_us:7.1f} us   p99 {t.p99_us:7.1f} us", flush=True)
    fd = next(t for t in timings if t.name.startswith("forward_dynamics"))
    met = fd.median_us <= TARGET_FD_US
    save_results(
        Path(__file__).parent / "results", "model", "Model hot paths",
        "python benchmarks/bench_model.py", timings, pinned=pinned,
        target={"forward_dynamics_median_us": TARGET_FD_US, "met": met},
        target_line=f"Target: forward dynamics ≤ {TARGET_FD_US:.0f} µs median — "
        f"{'met' if met else 'MISSED'} ({fd.median_us:.1f} µs).",
    )  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The stability and bandwidth report of a scenario's gains, step by step on the library API.

Run: ``python analysis/stability_report.py [--scenario line] [--kind all] [--out DIR]``
(the same report as ``uvms-opt report KIND --scenario S --out DIR``), then
``python analysis/check_report_html.py DIR/report.html`` to check the page.

The steps, each a call a user can continue from in python-control:

1. ``error_dynamics_along``: (23) at configurations of the plan (``control.StateSpace``,
   poles, ``control.damp``); ``channel_loops``: L_i(s) and ``control.stability_margins``;
2. ``filter_bandwidths``: G_f and e_δ/δ continuous and sampled (``control.bandwidth``);
3. ``bandwidth_analysis``: predicted against measured e_δ for a sweep of T (harness runs),
   the noise of IDC against T and the choice of T;
4. ``stability_analysis``: the EKF's linearized estimator and the sampled closed loop's
   spectral radius along the path;
5. ``build_report`` / ``write_report``: figures, report.{html,md,json}.
"""

import argparse

from uvms_opt.analysis import (
    build_report,
    channel_loops,
    error_dynamics,
    filter_bandwidths,
    write_report,
)
from uvms_opt.model.parameters import load_parameters
from uvms_opt.model.uvms import UVMSModel
from uvms_opt.sim import load
from uvms_opt.sim.plant import actuation_parameters


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="line")
    ap.add_argument("--kind", default="all", choices=("stability", "bandwidth", "all"))
    ap.add_argument("--out", default="out/report")
    ap.add_argument("--points", type=int, default=20)
    args = ap.parse_args()
    sc = load(args.scenario)
    model = UVMSModel(actuation_parameters(load_parameters(), sc.plant))
    xi0 = model.initial_state()[0]
    ed = error_dynamics(model, sc.controller.gains, xi0)
    print(f"(23) at the initial configuration: least damping {ed.least_damping:.4f}")
    print(ed.system)
    for c in channel_loops(model, sc.controller.gains, xi0, sc.controller.T, sc.dt):
        print(
            f"  {c.channel:>5}: GM {c.gain_margin:.2f}, PM {c.phase_margin:.1f} deg "
            f"at {c.gain_crossover:.2f} rad/s"
        )
    for f in filter_bandwidths([0.05, 0.1, 0.2, 0.4], sc.dt):
        print(
            f"  T = {f.T:g} s: bandwidth {f.bandwidth:.6g} rad/s, sampled {f.bandwidth_sampled:.6g}"
        )
    report = build_report(args.kind, sc, n_points=args.points)
    paths = write_report(report, args.out)
    print(report.data["summary"])
    print(f"wrote {len(paths)} files into {args.out}")


if __name__ == "__main__":
    main()

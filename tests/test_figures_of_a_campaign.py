"""A campaign's figures: one ``vs_<parameter>.png`` per varied parameter, each its own data."""

from pathlib import Path

import numpy as np

from uvms_opt.campaign.figures import write_figures
from uvms_opt.campaign.summary import SUMMARY_METRICS


def test_each_varied_parameter_gets_its_own_figure(tmp_path: Path) -> None:
    rng = np.random.default_rng(2)
    rows = []
    for i in range(6):
        draw = {
            "payload_mass": float(rng.uniform(0.5, 1.5)),
            "offset_x": float(rng.choice([-1, 1])),
        }
        for m in ("a", "b"):
            metrics = {k: float(rng.normal()) for k in SUMMARY_METRICS}
            rows.append(
                {
                    "index": i,
                    "method": m,
                    "seed": 0,
                    "current_scale": 1.0,
                    **draw,
                    **metrics,
                    "within_bounds": True,
                    "status": "ok",
                    "message": "",
                }
            )
    paths = write_figures(tmp_path, rows, ["a", "b"], SUMMARY_METRICS)
    names = sorted(p.name for p in paths)
    assert names == [
        "distributions.png",
        "paired_differences.png",
        "vs_offset_x.png",
        "vs_payload_mass.png",
    ]
    data = [p.read_bytes() for p in paths]
    assert all(d.startswith(b"\x89PNG") for d in data)
    assert len(set(data)) == len(data)  # the reused figure was redrawn for each parameter

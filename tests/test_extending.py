"""docs/extending.md: a user's own Task and Limit in the HQP through the public API only.

The page's code blocks are run in order, as written; the plan must keep the
limit where it binds and the task must act, and the page's printed numbers
must be what the code prints.
"""

import contextlib
import io
import re
from pathlib import Path

import numpy as np
import pytest

DOC = Path(__file__).resolve().parents[1] / "docs" / "extending.md"


def code_blocks(text: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


@pytest.fixture(scope="module")
def page() -> tuple[dict, str, str]:
    text = DOC.read_text()
    blocks = code_blocks(text)
    assert len(blocks) >= 4
    namespace: dict = {"__name__": "extending"}
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        for block in blocks:
            exec(compile(block, str(DOC), "exec"), namespace)
    return namespace, out.getvalue(), text


def test_the_depth_limit_holds_where_it_binds(page) -> None:
    ns, _, _ = page
    plan, plain, depth = ns["plan"], ns["plain"], ns["depth"]
    assert plan.ok and plain.ok
    z, z_plain = plan.xi[:, 2], plain.xi[:, 2]
    assert z_plain.max() > depth.z_max + 0.05  # the shipped stack goes deeper: it binds
    assert z.max() <= depth.z_max + 1e-6
    assert z.max() > depth.z_max - 1e-3  # and it is reached, not avoided by far
    assert set(plan.statuses) == {"optimal"}  # kept without relaxation
    assert plan.error_position.max() < 1e-3  # the end-effector task still met within 1 mm


def test_the_heading_task_acts(page) -> None:
    ns, _, _ = page
    plan, plain, xi0 = ns["plan"], ns["plain"], ns["xi0"]
    assert "heading" in plan.level_names and plan.level_names.index("heading") == 1
    assert np.abs(plan.xi[:, 5] - xi0[5]).max() < 1e-9
    assert np.degrees(np.abs(plain.xi[:, 5] - xi0[5]).max()) > 1.0


def test_the_page_prints_what_it_says(page) -> None:
    _, printed, text = page
    for line in printed.strip().splitlines():
        assert f"    {line}" in text, line


def test_the_library_depth_limit_equals_the_page(page, rng) -> None:
    from uvms_opt.planning import DepthLimit
    from uvms_opt.planning.tasks import StepContext

    ns, _, _ = page
    mine = ns["DepthLimit"](-1.0, 0.5, 0.3)
    shipped = DepthLimit(-1.0, 0.5, 0.3)
    model = ns["model"]
    for _ in range(10):
        xi = model.initial_state()[0] + rng.normal(0.0, 0.5, 9)
        step = StepContext.of(model, xi, 1.0, 0.02)
        a, b = mine.compute_qp_inequalities(step), shipped.compute_qp_inequalities(step)
        np.testing.assert_allclose(a.G, b.G, atol=1e-15)
        np.testing.assert_allclose(a.h, b.h, atol=1e-12)
        assert a.labels == b.labels


def test_the_closed_form_resolves_the_task_by_41_not_by_priority(page) -> None:
    """The page's claim: with the heading task as c2's secondary ψ drifts; the HQP holds it."""
    ns, _, _ = page
    drift = ns["psi_drift"]
    cf_heading, cf_plain, plan = ns["cf_heading"], ns["cf_plain"], ns["plan"]
    assert cf_heading.ok and cf_heading.error_position.max() < 1e-3
    assert drift(cf_heading) > drift(cf_plain) > 1.0 > 1e-9 > drift(plan)
    # at 9 s the primary's part turns ψ against the task and the projection gives back less
    v_s, from_primary, from_secondary = ns["v_s"], ns["from_primary"], ns["from_secondary"]
    assert from_primary[0] < 0.0 < from_secondary[0] < v_s[0]

"""Tests of uvms_opt.control.mamdani and .fuzzy: the Table-1 system and the compensator (30)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from uvms_opt.control.fuzzy import (
    LABELS,
    RULE_TABLE,
    TABLE2_PAIRS,
    FuzzyCompensator,
    mamdani_centroid,
    mamdani_centroids,
)
from uvms_opt.control.mamdani import _centroid_of_cuts
from uvms_opt.exceptions import DimensionError, ParameterError, UvmsError

# Table 1 as printed (rows |e_i| ZE..PB, columns |e_j| ZE..PB), independent of the module.
PAPER_TABLE1 = (
    "ZE ZE PS PM",
    "PS PS PM PB",
    "PM PM PB PB",
    "PB PB PB PB",
)
TABLE1 = tuple(tuple(LABELS.index(w) for w in row.split()) for row in PAPER_TABLE1)

GRID = np.linspace(0.0, 1.0, 33)  # 33 × 33 = 1089 pairs; k/32 never hits 1/3 or 2/3
N_ORACLE = 1001
ABC = (
    (0.0, 0.0, 1.0 / 3.0),
    (0.0, 1.0 / 3.0, 2.0 / 3.0),
    (1.0 / 3.0, 2.0 / 3.0, 1.0),
    (2.0 / 3.0, 1.0, 1.0),
)
# scikit-fuzzy 0.5 calls np.maximum with three positional arguments (numpy ≥ 2.x deprecation).
pytestmark = pytest.mark.filterwarnings(
    "ignore:Passing more than 2 positional arguments:DeprecationWarning"
)

EPS = np.array([0.1, -0.2, 0.3, 0.0, 0.05, 0.02, -0.01, 0.03, 0.04])


def grid_pairs() -> tuple[np.ndarray, np.ndarray]:
    xi, xj = np.meshgrid(GRID, GRID, indexing="ij")
    return xi.ravel(), xj.ravel()


# ------------------------------------------------------------------ independent reference


def brute_force_centroid(x_i: float, x_j: float, m: int = 100_001) -> float:
    """Max–min Mamdani centroid by dense trapezoidal quadrature, written from the spec only."""
    peaks = np.arange(4) / 3.0

    def tri(x: np.ndarray | float) -> np.ndarray:
        return np.maximum(0.0, 1.0 - np.abs(np.subtract.outer(x, peaks)) * 3.0)

    mu_i = tri(min(max(x_i, 0.0), 1.0))
    mu_j = tri(min(max(x_j, 0.0), 1.0))
    w = np.zeros(4)
    for a in range(4):
        for b in range(4):
            k = TABLE1[a][b]
            w[k] = max(w[k], min(mu_i[a], mu_j[b]))
    y = np.linspace(0.0, 1.0, m)
    mu = np.max(np.minimum(w, tri(y)), axis=1)
    return float(np.trapezoid(y * mu, y) / np.trapezoid(mu, y))


# ------------------------------------------------------------------ scikit-fuzzy oracle


def build_skfuzzy(n: int) -> Any:
    fuzz = pytest.importorskip("skfuzzy")
    ctrl = pytest.importorskip("skfuzzy.control")
    u = np.linspace(0.0, 1.0, n)
    ei = ctrl.Antecedent(u, "ei")
    ej = ctrl.Antecedent(u, "ej")
    rho = ctrl.Consequent(u, "rho", defuzzify_method="centroid")
    for var in (ei, ej, rho):
        for label, abc in zip(LABELS, ABC, strict=True):
            var[label] = fuzz.trimf(u, list(abc))
    rules = [
        ctrl.Rule(ei[LABELS[a]] & ej[LABELS[b]], rho[LABELS[TABLE1[a][b]]])
        for a in range(4)
        for b in range(4)
    ]
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))


@pytest.fixture(scope="module")
def oracle_grid() -> np.ndarray:
    """scikit-fuzzy's centroid on the 33 × 33 grid, N = 1001 (computed once, ≈ 1 s)."""
    sim = build_skfuzzy(N_ORACLE)
    xi, xj = grid_pairs()
    sim.input["ei"] = xi
    sim.input["ej"] = xj
    sim.compute()
    return np.asarray(sim.output["rho"], dtype=float)


def test_discretized_matches_skfuzzy_on_grid(oracle_grid: np.ndarray) -> None:
    xi, xj = grid_pairs()
    ours = mamdani_centroids(xi, xj, discretization=N_ORACLE)
    assert ours.shape == oracle_grid.shape == (1089,)
    # Required 1e-6; measured 0.0 (bit-identical) with scikit-fuzzy 0.5.0, so hold it tight.
    np.testing.assert_allclose(ours, oracle_grid, rtol=0.0, atol=1e-12)


def test_discretized_matches_skfuzzy_scalar_path() -> None:
    """The scalar ControlSystemSimulation path, incl. vertices and out-of-range inputs."""
    rng = np.random.default_rng(7)
    pts = rng.uniform(-0.2, 1.2, size=(30, 2))
    pts[:8] = np.array(
        [[0, 0], [1, 1], [1 / 3, 0], [2 / 3, 1 / 3], [1, 0], [0, 1], [1 / 3, 2 / 3], [0.5, 1 / 6]]
    )
    for n in (N_ORACLE, 400):  # 400: vertices between grid points; 1001: also
        sim = build_skfuzzy(n)
        for a, b in pts:
            sim.input["ei"] = float(a)
            sim.input["ej"] = float(b)
            sim.compute()
            assert mamdani_centroid(a, b, discretization=n) == pytest.approx(
                sim.output["rho"], abs=1e-12
            )


# ------------------------------------------------------------------ exact mode


def test_rule_table_is_table1() -> None:
    assert LABELS == ("ZE", "PS", "PM", "PB")
    assert RULE_TABLE == TABLE1


@pytest.mark.parametrize(
    ("x_i", "x_j", "expected"),
    [
        (0.0, 0.0, 1.0 / 9.0),  # ZE alone, triangle (0, 0, 1/3)
        (1.0, 1.0, 8.0 / 9.0),  # PB alone
        (1.0 / 3.0, 0.0, 1.0 / 3.0),  # PS alone (PS, ZE) → PS
        (2.0 / 3.0, 0.0, 2.0 / 3.0),  # PM alone
        (0.0, 2.0 / 3.0, 1.0 / 3.0),  # (ZE, PM) → PS
        (0.0, 1.0, 2.0 / 3.0),  # (ZE, PB) → PM
        (0.0, 1.0 / 6.0, 7.0 / 54.0),  # ZE clipped at 1/2
        (-3.0, 5.0, 2.0 / 3.0),  # clipped to (0, 1)
        (np.inf, -np.inf, 8.0 / 9.0),  # clipped to (1, 0): (PB, ZE) → PB
    ],
)
def test_exact_known_values(x_i: float, x_j: float, expected: float) -> None:
    assert mamdani_centroid(x_i, x_j) == pytest.approx(expected, abs=1e-15)


def test_exact_centroid_of_arbitrary_cuts() -> None:
    """The integrator on any cut vector w ∈ [0, 1]⁴, incl. adjacent cuts both > 1/2.

    (With partition-of-unity inputs two adjacent output cuts never both exceed 1/2,
    so this exercises kinks the rule base alone cannot reach.)
    """
    rng = np.random.default_rng(4)
    cuts = rng.uniform(0.0, 1.0, size=(40, 4))
    cuts[:5] = np.array(
        [
            [0.8, 0.9, 0.0, 0.0],
            [0.0, 0.7, 0.95, 0.6],
            [1.0, 1.0, 1.0, 1.0],
            [0.0, 0.0, 0.0, 0.2],
            [0.3, 0.0, 0.0, 0.9],
        ]
    )
    y = np.linspace(0.0, 1.0, 100_001)
    tri = np.maximum(0.0, 1.0 - np.abs(3.0 * y[:, None] - np.arange(4)))
    for w in cuts:
        mu = np.max(np.minimum(w, tri), axis=1)
        ref = np.trapezoid(y * mu, y) / np.trapezoid(mu, y)
        assert _centroid_of_cuts(w) == pytest.approx(ref, abs=1e-9)
    assert _centroid_of_cuts(np.zeros(4)) == 0.0  # empty aggregate: guarded, no 0/0


def test_exact_matches_dense_quadrature() -> None:
    rng = np.random.default_rng(3)
    pts = rng.uniform(0.0, 1.0, size=(60, 2))
    pts[:6] = [[0.5, 0.5], [0.2, 0.9], [0.9, 0.2], [1 / 3, 1 / 3], [0.6, 0.7], [0.99, 0.01]]
    ours = mamdani_centroids(pts[:, 0], pts[:, 1])
    ref = np.array([brute_force_centroid(a, b) for a, b in pts])
    # Quadrature error ~ h² with h = 1e-5; measured max 1e-11.
    np.testing.assert_allclose(ours, ref, rtol=0.0, atol=1e-9)


def test_scalar_and_vector_agree_and_range() -> None:
    xi, xj = grid_pairs()
    vec = mamdani_centroids(xi, xj)
    assert vec[0] == mamdani_centroid(0.0, 0.0)
    for n in range(0, 1089, 97):
        assert vec[n] == mamdani_centroid(xi[n], xj[n])
    assert np.all(vec >= 1.0 / 9.0 - 1e-15)
    assert np.all(vec <= 8.0 / 9.0 + 1e-15)
    assert mamdani_centroids(np.zeros((2, 3)), 0.5).shape == (2, 3)


def test_exact_vs_discretized_distance_shrinks() -> None:
    xi, xj = grid_pairs()
    exact = mamdani_centroids(xi, xj)
    err = {n: float(np.abs(mamdani_centroids(xi, xj, n) - exact).max()) for n in (201, 1001, 2001)}
    # Measured on this grid: 4.13e-5 (201), 1.35e-6 (1001), 3.66e-7 (2001): O(1/N²).
    assert err[1001] < 2e-6
    assert err[2001] < err[201] / 50.0
    assert err[2001] < err[1001] < err[201]


def test_discretized_with_vertices_on_grid() -> None:
    """N ≡ 1 (mod 3) puts 1/3 and 2/3 on the grid: O(1/N²) everywhere, vertices included."""
    rng = np.random.default_rng(11)
    pts = rng.uniform(0.0, 1.0, size=(200, 2))
    pts[:30] = np.round(pts[:30] * 3.0) / 3.0
    d = mamdani_centroids(pts[:, 0], pts[:, 1], 1000) - mamdani_centroids(pts[:, 0], pts[:, 1])
    assert np.abs(d).max() < 2e-6  # measured 8.8e-7


def _table_strict_cells(axis: int) -> np.ndarray:
    """ok[si, sj]: all four rules of the cell strictly increase along ``axis``."""
    r = np.array(TABLE1)
    ok = np.zeros((3, 3), dtype=bool)
    for si in range(3):
        for sj in range(3):
            if axis == 0:
                ok[si, sj] = all(r[si + 1, b] > r[si, b] for b in (sj, sj + 1))
            else:
                ok[si, sj] = all(r[a, sj + 1] > r[a, sj] for a in (si, si + 1))
    return ok


def _cells(lo: float, hi: float) -> list[int]:
    """Label cells [s/3, (s+1)/3] touched by [lo, hi] (closed cells for a point)."""
    if lo == hi:
        return [s for s in range(3) if s / 3 <= lo <= (s + 1) / 3]
    return [s for s in range(3) if s / 3 < hi and (s + 1) / 3 > lo]


def test_monotone_where_rule_table_strictly_increases() -> None:
    g = np.linspace(0.0, 1.0, 201)
    xi, xj = np.meshgrid(g, g, indexing="ij")
    c = mamdani_centroids(xi, xj)
    for axis in (0, 1):
        ok = _table_strict_cells(axis)
        checked = 0
        for m in range(g.size - 1):
            for fixed in range(g.size):
                step = _cells(g[m], g[m + 1])
                other = _cells(g[fixed], g[fixed])
                cells = [(s, o) if axis == 0 else (o, s) for s in step for o in other]
                if not all(ok[a, b] for a, b in cells):
                    continue
                lo, hi = ((m, fixed), (m + 1, fixed)) if axis == 0 else ((fixed, m), (fixed, m + 1))
                assert c[hi] >= c[lo] - 1e-14, (axis, g[m], g[fixed])
                checked += 1
        assert checked > 10_000


def test_max_min_dip_where_adjacent_rules_agree() -> None:
    """Max–min inference is not monotone across equal adjacent consequents (documented).

    x_i = 0.075, x_j ∈ [0, 1/3]: rules (ZE, ZE) and (ZE, PS) both give ZE, and their
    max dips to 1/2 at x_j = 1/6, so the output rises then falls back.
    """
    mid = mamdani_centroid(0.075, 1.0 / 6.0)
    assert mid > mamdani_centroid(0.075, 0.0) + 1e-3
    assert mid > mamdani_centroid(0.075, 1.0 / 3.0) + 1e-3
    assert mamdani_centroid(0.075, 0.0) == pytest.approx(mamdani_centroid(0.075, 1.0 / 3.0))


# ------------------------------------------------------------------ compensator


def make_comp(**kw: object) -> FuzzyCompensator:
    args: dict[str, object] = {
        "rho_max": np.linspace(0.5, 1.3, 9),
        "scales": np.array([0.5, 0.5, 0.5, 0.2, 0.2, 0.3, 0.4, 0.4, 0.4]),
        "epsilon": EPS,
    }
    args.update(kw)
    return FuzzyCompensator(**args)  # type: ignore[arg-type]


def test_gains_denormalize_the_pair_centroids() -> None:
    comp = make_comp()
    rng = np.random.default_rng(5)
    for _ in range(50):
        e = rng.normal(size=9) * 0.4
        rho = comp.gains(e)
        x = np.clip(np.abs(e) / comp.scales, 0.0, 1.0)
        np.testing.assert_array_equal(comp.normalized_inputs(e), x)
        for i, j in TABLE2_PAIRS:
            assert rho[i] == pytest.approx(
                comp.rho_max[i] * mamdani_centroid(x[i], x[j]), abs=1e-15
            )
        np.testing.assert_array_equal(comp.gains(-e), rho)  # magnitudes only


def test_rho4_is_always_zero() -> None:
    comp = make_comp(rho_max=np.full(9, 5.0))
    rng = np.random.default_rng(8)
    for _ in range(200):
        e = rng.normal(size=9) * rng.choice([1e-3, 0.1, 10.0])
        assert comp.gains(e)[3] == 0.0
        assert comp.compensation(e, rng.normal(size=9))[3] == 0.0
    assert comp.gains(np.full(9, np.inf))[3] == 0.0


# Table 2, 1-based, as printed: ρ_i ← (e_i, e_j).
PAPER_TABLE2 = {
    1: (1, 6),
    2: (2, 6),
    3: (3, 5),
    5: (5, 3),
    6: (6, 2),
    7: (7, 2),
    8: (8, 9),
    9: (9, 8),
}


def test_pairing_of_table2() -> None:
    assert sorted((i - 1, j - 1) for i, (_, j) in PAPER_TABLE2.items()) == sorted(TABLE2_PAIRS)
    comp = make_comp()
    base = 0.4 * comp.scales
    rho0 = comp.gains(base)
    for p in range(1, 10):  # perturb e_p (1-based)
        e = base.copy()
        e[p - 1] = 0.9 * comp.scales[p - 1]
        changed = {k + 1 for k in np.flatnonzero(comp.gains(e) != rho0)}
        expected = {i for i, pair in PAPER_TABLE2.items() if p in pair}
        assert changed == expected, p
    # The brief's example: e6 moves ρ1, ρ2 (as e_j) and ρ6 (as e_i), not ρ3.
    e = base.copy()
    e[5] *= 2.0
    d = comp.gains(e) != rho0
    assert d[0] and d[1] and d[5] and not d[2]


def test_compensation_is_rho_delta_plus_epsilon() -> None:
    comp = make_comp()
    rng = np.random.default_rng(9)
    e = rng.normal(size=9) * 0.3
    delta_hat = rng.normal(size=9) * 20.0
    u = comp.compensation(e, delta_hat)
    np.testing.assert_allclose(u, comp.gains(e) * delta_hat + EPS, rtol=0.0, atol=1e-12)
    np.testing.assert_array_equal(comp.compensation(np.zeros(9), np.zeros(9)), EPS)


def test_discretized_compensator() -> None:
    exact = make_comp()
    disc = make_comp(discretization=1001)
    assert disc.discretization == 1001 and exact.discretization is None
    rng = np.random.default_rng(10)
    e = rng.normal(size=9) * 0.3
    x = exact.normalized_inputs(e)
    rho = disc.gains(e)
    for i, j in TABLE2_PAIRS:
        assert rho[i] == pytest.approx(disc.rho_max[i] * mamdani_centroid(x[i], x[j], 1001))
    assert rho[3] == 0.0
    np.testing.assert_allclose(rho, exact.gains(e), atol=5e-3)


def test_parameters_are_copied_and_read_only() -> None:
    rho_max = np.ones(9)
    comp = make_comp(rho_max=rho_max)
    rho_max[0] = 100.0
    assert comp.rho_max[0] == 1.0
    with pytest.raises(ValueError):
        comp.rho_max[0] = 2.0
    assert "FuzzyCompensator(" in repr(comp)


# ------------------------------------------------------------------ bad inputs


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"rho_max": np.r_[np.ones(8), -0.1]}, "rho_max"),
        ({"rho_max": np.r_[np.ones(8), np.nan]}, "rho_max"),
        ({"scales": np.r_[np.ones(8), 0.0]}, "scales"),
        ({"scales": np.r_[-np.ones(1), np.ones(8)]}, "scales"),
        ({"scales": np.r_[np.ones(8), np.inf]}, "scales"),
        ({"epsilon": np.r_[np.zeros(8), np.inf]}, "epsilon"),
        ({"epsilon": np.r_[np.zeros(3), 0.1, np.zeros(5)]}, "epsilon[3]"),  # ε_4 ≠ 0
        ({"discretization": 1}, "discretization"),
        ({"discretization": 2.5}, "discretization"),
        ({"discretization": True}, "discretization"),
    ],
)
def test_bad_parameters_name_the_field(kw: dict[str, object], field: str) -> None:
    with pytest.raises(ParameterError) as info:
        make_comp(**kw)
    assert info.value.field == field
    assert isinstance(info.value, UvmsError) and isinstance(info.value, ValueError)


@pytest.mark.parametrize("field", ["scales", "epsilon"])
def test_bad_shapes_name_the_argument(field: str) -> None:
    with pytest.raises(DimensionError) as info:
        make_comp(**{field: np.ones(8)})
    assert info.value.name == field and info.value.expected == (9,)
    # the size is rho_max's
    with pytest.raises(DimensionError) as info:
        make_comp(rho_max=np.ones(8), pairs=[(0, 5)])
    assert info.value.name == "scales" and info.value.expected == (8,)
    with pytest.raises(ParameterError, match="rho_max"):
        make_comp(rho_max=np.ones((9, 1)))
    with pytest.raises(ParameterError, match="rho_max"):
        make_comp(rho_max=np.ones(5))


# ------------------------------------------------------------------ another arm


def test_table2_pairs_are_the_default_for_the_papers_nine_coordinates() -> None:
    default = make_comp()
    explicit = make_comp(pairs=list(TABLE2_PAIRS))
    assert default.pairs == TABLE2_PAIRS == explicit.pairs and default.n_dof == 9
    rng = np.random.default_rng(12)
    for _ in range(50):
        e = rng.normal(size=9) * 0.4
        np.testing.assert_array_equal(default.gains(e), explicit.gains(e))


def test_a_compensator_for_a_two_joint_arm() -> None:
    # 6 + 2 coordinates: the vehicle pairs of Table 2, the joints paired with each other
    pairs = [(0, 5), (1, 5), (2, 4), (4, 2), (5, 1), (6, 7), (7, 6)]
    eps = np.r_[0.1, -0.2, 0.3, 0.0, 0.4, -0.5, 0.6, -0.7]
    with pytest.raises(ParameterError) as info:
        FuzzyCompensator(np.ones(8), np.full(8, 0.3), eps)  # Table 2 is for 9 coordinates
    assert info.value.field == "pairs" and "8 coordinates" in str(info.value)
    comp = FuzzyCompensator(np.linspace(0.5, 1.2, 8), np.full(8, 0.3), eps, pairs=pairs)
    assert comp.n_dof == 8 and comp.pairs == tuple(pairs)
    rng = np.random.default_rng(13)
    for _ in range(20):
        e = rng.normal(size=8) * 0.3
        rho = comp.gains(e)
        x = comp.normalized_inputs(e)
        assert rho.shape == (8,) and rho[3] == 0.0
        for i, j in pairs:
            assert rho[i] == pytest.approx(comp.rho_max[i] * mamdani_centroid(x[i], x[j]))
        delta_hat = rng.normal(size=8)
        np.testing.assert_allclose(comp.compensation(e, delta_hat), rho * delta_hat + eps)
    disc = FuzzyCompensator(
        np.linspace(0.5, 1.2, 8), np.full(8, 0.3), eps, discretization=1000, pairs=pairs
    )
    np.testing.assert_allclose(disc.gains(e), comp.gains(e), atol=5e-3)
    with pytest.raises(DimensionError) as dim:
        comp.gains(np.zeros(9))
    assert dim.value.expected == (8,)
    assert "pairs=" in repr(comp)


@pytest.mark.parametrize(
    "pairs",
    [
        [],  # none
        [(0, 9)],  # j out of range
        [(-1, 2)],  # i out of range
        [(0, 5), (0, 4)],  # ρ_1 twice
        [(3, 4)],  # roll
        [(2, 2)],  # e_i with itself
        [(0.0, 5.0)],  # not integers
        [(0, 5, 1)],  # not pairs
        "x",
    ],
)
def test_bad_pairs_are_named(pairs: object) -> None:
    with pytest.raises(ParameterError) as info:
        make_comp(pairs=pairs)
    assert info.value.field == "pairs"


def test_bad_call_arguments() -> None:
    comp = make_comp()
    with pytest.raises(DimensionError, match=r"^e:"):
        comp.gains(np.zeros(6))
    with pytest.raises(DimensionError, match=r"^delta_hat:"):
        comp.compensation(np.zeros(9), np.zeros((9, 1)))
    with pytest.raises(ParameterError) as info:
        comp.gains(np.r_[np.zeros(8), np.nan])
    assert info.value.field == "e"
    with pytest.raises(ParameterError) as info:
        make_comp(discretization=101).gains(np.r_[np.nan, np.zeros(8)])
    assert info.value.field == "e"
    for args, field in [((np.nan, 0.0), "x_i"), ((0.0, np.nan), "x_j"), (("a", 0.0), "x_i")]:
        with pytest.raises(ParameterError) as info:
            mamdani_centroid(*args)  # type: ignore[arg-type]
        assert info.value.field == field
    with pytest.raises(ParameterError) as info:
        mamdani_centroid(0.1, 0.2, discretization=0)
    assert info.value.field == "discretization"
    with pytest.raises(ParameterError) as info:
        mamdani_centroids(np.array([0.1, np.nan]), 0.3)
    assert info.value.field == "x_i"
    with pytest.raises(DimensionError):
        mamdani_centroids(np.zeros(3), np.zeros(4))

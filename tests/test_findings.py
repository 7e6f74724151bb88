"""The verdict rule of a claimed ranking on a campaign (uvms_opt.campaign.findings)."""

import numpy as np
import pytest

from uvms_opt.campaign.findings import (
    DOES_NOT_HOLD,
    HOLDS,
    MIN_PAIRS,
    NOT_SIGNIFICANT,
    Claim,
    judge,
    verdict,
)
from uvms_opt.campaign.summary import SUMMARY_METRICS, summarize
from uvms_opt.exceptions import ParameterError


def _summary(a: np.ndarray, b: np.ndarray, order=("a", "b")) -> dict:
    """A campaign of methods a, b whose iae_pos are ``a``, ``b`` per draw (other metrics 1)."""
    rows = []
    for i, (x, y) in enumerate(zip(a, b, strict=True)):
        for m, v in (("a", x), ("b", y)):
            row = dict.fromkeys(SUMMARY_METRICS, 1.0) | {"iae_pos": float(v)}
            rows.append(row | {"index": i, "method": m, "status": "ok", "within_bounds": True})
    return summarize(rows, list(order), (60.0, 3.0), seed=1)


rng = np.random.default_rng(5)
BASE = rng.uniform(1.0, 2.0, 40)


def test_a_lower_paired_median_holds_a_higher_one_does_not():
    s = _summary(BASE - 0.2 + rng.normal(0.0, 0.05, 40), BASE)
    j = judge(s, Claim("iae_pos", "a", "b"))
    assert j.verdict == HOLDS and j.n == 40 and j.ci_high < 0.0
    assert j.median == pytest.approx(-0.2, abs=0.05)
    assert j.reduction_pct == pytest.approx(-100.0 * j.median / j.median_than)
    back = judge(s, Claim("iae_pos", "b", "a"))  # the summary's pair is a - b: negated
    assert back.verdict == DOES_NOT_HOLD
    assert (back.median, back.ci_low, back.ci_high) == (-j.median, -j.ci_high, -j.ci_low)


def test_the_pair_in_either_order_gives_the_same_judgement():
    a = BASE - 0.2 + rng.normal(0.0, 0.05, 40)
    one = judge(_summary(a, BASE, ("a", "b")), Claim("iae_pos", "a", "b"))
    two = judge(_summary(a, BASE, ("b", "a")), Claim("iae_pos", "a", "b"))
    assert one.verdict == two.verdict == HOLDS
    assert one.median == pytest.approx(two.median) and one.n == two.n


def test_a_difference_lost_in_the_noise_is_not_significant():
    noise = rng.normal(0.0, 0.3, 40)
    s = _summary(BASE + noise - np.median(noise), BASE)
    j = judge(s, Claim("iae_pos", "a", "b"))
    assert j.ci_low < 0.0 < j.ci_high and j.verdict == NOT_SIGNIFICANT


def test_too_few_pairs_are_not_significant_whatever_the_ci():
    n = MIN_PAIRS - 1
    s = _summary(BASE[:n] - 1.0, BASE[:n])
    assert judge(s, Claim("iae_pos", "a", "b")).verdict == NOT_SIGNIFICANT
    assert verdict(MIN_PAIRS, -2.0, -1.0) == HOLDS and verdict(MIN_PAIRS, 1.0, 2.0) == DOES_NOT_HOLD
    assert verdict(MIN_PAIRS, -1.0, 0.0) == NOT_SIGNIFICANT  # a CI touching 0 does not exclude it
    assert verdict(100, None, None) == NOT_SIGNIFICANT


def test_a_claim_on_a_method_or_metric_not_in_the_campaign_is_refused():
    s = _summary(BASE, BASE)
    with pytest.raises(ParameterError, match="'c' not in the campaign"):
        judge(s, Claim("iae_pos", "a", "c"))
    with pytest.raises(ParameterError, match="'wall_s' not summarized"):
        judge(s, Claim("wall_s", "a", "b"))

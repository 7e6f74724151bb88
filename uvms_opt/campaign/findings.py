"""Whether a claimed ranking of two methods holds on a campaign: the rule, in code.

A *claim* says that method ``better`` has a lower ``metric`` than method
``than`` (every summarized metric is better lower). On a campaign's summary
(:func:`~.summary.summarize`) its verdict is read from the paired
difference ``better − than`` on the draws where both reached their end:

- **holds**: the bootstrap 95 % CI of the paired median lies below 0;
- **does not hold**: the CI lies above 0;
- **not significant**: the CI contains 0, or fewer than :data:`MIN_PAIRS` pairs.

The CI is the summary's: BCa bootstrap of the median, 2000 resamples, 95 %
(α = 0.05 two-sided per claim, no correction for the number of claims).
The Wilcoxon p-value is reported beside it, not used by the rule.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ..exceptions import ParameterError

__all__ = [
    "ALPHA",
    "DOES_NOT_HOLD",
    "HOLDS",
    "MIN_PAIRS",
    "NOT_SIGNIFICANT",
    "Claim",
    "Judgement",
    "judge",
    "verdict",
]

HOLDS = "holds"
DOES_NOT_HOLD = "does not hold"
NOT_SIGNIFICANT = "not significant"
ALPHA = 0.05
"""1 − the confidence level of the summary's CIs."""
MIN_PAIRS = 5
"""Fewer pairs than this: not significant, whatever the CI (too few to bootstrap)."""


@dataclass(frozen=True)
class Claim:
    """``better`` has a lower ``metric`` than ``than`` (method names of a campaign)."""

    metric: str
    better: str
    than: str


@dataclass(frozen=True)
class Judgement:
    """A claim on one campaign.

    Attributes
    ----------
    claim
        The claim.
    n
        Pairs (draws where both methods reached their end).
    median_better, median_than
        Each method's median of the metric over its finished runs (the metric's unit).
    median, ci_low, ci_high
        The paired difference better − than: median and bootstrap 95 % CI (the metric's unit).
    p_wilcoxon
        Two-sided Wilcoxon signed-rank p-value of a zero median (None: no nonzero difference).
    verdict
        :data:`HOLDS`, :data:`DOES_NOT_HOLD` or :data:`NOT_SIGNIFICANT` (:func:`verdict`).
    """

    claim: Claim
    n: int
    median_better: float | None
    median_than: float | None
    median: float | None
    ci_low: float | None
    ci_high: float | None
    p_wilcoxon: float | None
    verdict: str

    @property
    def reduction_pct(self) -> float | None:
        """−median(better − than) / median(than) × 100: the claim's size as the paper states it."""
        if self.median is None or not self.median_than:
            return None
        return -100.0 * self.median / self.median_than


def verdict(n: int, ci_low: float | None, ci_high: float | None) -> str:
    """The rule on a paired difference better − than with ``n`` pairs and its 95 % CI."""
    if n < MIN_PAIRS or ci_low is None or ci_high is None:
        return NOT_SIGNIFICANT
    if ci_high < 0.0:
        return HOLDS
    if ci_low > 0.0:
        return DOES_NOT_HOLD
    return NOT_SIGNIFICANT


def _neg(x: float | None) -> float | None:
    return None if x is None else -x


def judge(summary: Mapping[str, Any], claim: Claim) -> Judgement:
    """``claim`` on a campaign's ``summary`` (``summary.json``'s structure).

    The summary's pair may be ``better - than`` or ``than - better`` (its
    methods' order); the second is negated.

    Raises
    ------
    ParameterError
        Field ``claim``: a method or the metric not in the summary.
    """
    methods = summary.get("methods", {})
    for m in (claim.better, claim.than):
        if m not in methods:
            raise ParameterError(
                "claim", f"method {m!r} not in the campaign ({', '.join(methods)})"
            )
    if claim.metric not in summary.get("metrics", ()):
        raise ParameterError(
            "claim", f"metric {claim.metric!r} not summarized ({', '.join(summary['metrics'])})"
        )
    pairs = summary.get("pairs", {})
    forward = pairs.get(f"{claim.better} - {claim.than}")
    if forward is not None:
        d = forward["metrics"][claim.metric]
        med, low, high = d["median"], d["ci_low"], d["ci_high"]
    else:
        back = pairs.get(f"{claim.than} - {claim.better}")
        if back is None:
            raise ParameterError(
                "claim", f"no pair of {claim.better} and {claim.than} in the summary"
            )
        d = back["metrics"][claim.metric]
        med, low, high = _neg(d["median"]), _neg(d["ci_high"]), _neg(d["ci_low"])
    return Judgement(
        claim=claim,
        n=int(d["n"]),
        median_better=methods[claim.better]["metrics"][claim.metric]["median"],
        median_than=methods[claim.than]["metrics"][claim.metric]["median"],
        median=med,
        ci_low=low,
        ci_high=high,
        p_wilcoxon=d["p_wilcoxon"],
        verdict=verdict(int(d["n"]), low, high),
    )

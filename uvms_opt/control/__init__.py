"""Control: the fuzzy compensator of (30)–(31) (tracking law, IDC and H∞-EKF to follow)."""

from .fuzzy import FuzzyCompensator, mamdani_centroid, mamdani_centroids

__all__ = ["FuzzyCompensator", "mamdani_centroid", "mamdani_centroids"]

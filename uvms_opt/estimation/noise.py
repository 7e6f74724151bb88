"""Measurement noise on ξ (docs/model.md §11): Gaussian, a mean (bias) and a standard deviation."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ..exceptions import DimensionError, ParameterError

__all__ = ["MeasurementNoise", "paper_noise"]


@dataclass(frozen=True, eq=False)
class MeasurementNoise:
    """Noise ``z − ξ ~ N(mean, diag(sigma²))`` on each coordinate of ξ.

    Attributes
    ----------
    mean
        Mean (bias) per coordinate (6+n,) [m, rad].
    sigma
        Standard deviation per coordinate (6+n,) [m, rad], ≥ 0.
    """

    mean: np.ndarray
    sigma: np.ndarray

    def __post_init__(self) -> None:
        mean = np.array(self.mean, dtype=float)
        sigma = np.array(self.sigma, dtype=float)
        if mean.ndim != 1:
            raise ParameterError("noise.mean", f"must be a vector, got shape {mean.shape}")
        if sigma.shape != mean.shape:
            raise DimensionError("noise.sigma", mean.shape, sigma.shape)
        if not (np.isfinite(mean).all() and np.isfinite(sigma).all()) or (sigma < 0.0).any():
            raise ParameterError("noise.sigma", "must be finite and >= 0 (mean finite)")
        mean.setflags(write=False)
        sigma.setflags(write=False)
        object.__setattr__(self, "mean", mean)
        object.__setattr__(self, "sigma", sigma)

    @classmethod
    def none(cls, size: int) -> MeasurementNoise:
        """No noise on ``size`` coordinates."""
        return cls(np.zeros(size), np.zeros(size))

    @property
    def covariance(self) -> np.ndarray:
        """diag(σ²) (6+n, 6+n), the R of an EKF that knows the noise level."""
        return np.diag(self.sigma**2)

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        """One draw of the noise (6+n,) from ``rng``."""
        return self.mean + self.sigma * rng.standard_normal(self.mean.shape[0])

    def samples(self, rng: np.random.Generator, count: int) -> np.ndarray:
        """``count`` draws of the noise (count, 6+n) from ``rng``, in one call.

        Row k is the draw that the (k+1)-th call of :meth:`sample` would give:
        the generator's normals fill the array in order, and the mean and the
        scaling act entry by entry.

        Raises
        ------
        ParameterError
            ``count`` not an integer ≥ 0.
        """
        if isinstance(count, bool) or not isinstance(count, int | np.integer) or count < 0:
            raise ParameterError("count", f"must be an integer >= 0, got {count!r}")
        return self.mean + self.sigma * rng.standard_normal((count, self.mean.shape[0]))

    def measure(self, xi: npt.ArrayLike, rng: np.random.Generator) -> np.ndarray:
        """Z = ξ + noise (6+n,)."""
        return np.asarray(xi, dtype=float) + self.sample(rng)


def paper_noise(n_joints: int = 3) -> MeasurementNoise:
    """The paper's (§5.1): position 0.01 ± 0.01 m, attitude 0.5 ± 0.5°, joints 0.05 ± 0.05°."""
    per = np.concatenate(
        [np.full(3, 0.01), np.full(3, np.radians(0.5)), np.full(n_joints, np.radians(0.05))]
    )
    return MeasurementNoise(per, per.copy())

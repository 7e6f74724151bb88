import numpy as np
import pytest

import uvms_opt


@pytest.fixture(scope="session")
def model() -> uvms_opt.UVMSModel:
    return uvms_opt.load_model()


@pytest.fixture()
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)


def random_state(rng: np.random.Generator, n_dof: int = 9) -> tuple[np.ndarray, np.ndarray]:
    """A random configuration (pitch away from ±90°) and velocity."""
    xi = np.concatenate(
        [
            rng.uniform(-5.0, 5.0, 3),
            rng.uniform(-0.6, 0.6, 3) * np.array([1.0, 1.0, 5.0]),
            rng.uniform(-2.0, 2.0, n_dof - 6),
        ]
    )
    zeta = np.concatenate(
        [rng.uniform(-1.0, 1.0, 3), rng.uniform(-0.5, 0.5, 3), rng.uniform(-1.0, 1.0, n_dof - 6)]
    )
    return xi, zeta

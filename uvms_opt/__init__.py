"""uvms_opt: motion planning and coordinated control of underwater vehicle-manipulator systems.

The model's names (:class:`UVMSModel`, :func:`load_model`, …) are imported on
first use, so that the light modules (exceptions, names, output folders) can
be imported without numpy and numba: the command line checks its ``--out``
before it loads them.
"""

from importlib import import_module
from importlib.metadata import PackageNotFoundError, version
from typing import TYPE_CHECKING, Any

from .exceptions import ConfigError, DimensionError, ParameterError, UvmsError

if TYPE_CHECKING:
    from .model import ModelOptions, UVMSModel, UVMSParameters, load_model, load_parameters

try:
    __version__ = version("uvms-opt")
except PackageNotFoundError:  # pragma: no cover - source tree without install
    __version__ = "0+unknown"

_LAZY = ("ModelOptions", "UVMSModel", "UVMSParameters", "load_model", "load_parameters")

__all__ = [
    "ConfigError",
    "DimensionError",
    "ModelOptions",
    "ParameterError",
    "UVMSModel",
    "UVMSParameters",
    "UvmsError",
    "__version__",
    "load_model",
    "load_parameters",
]


def __getattr__(name: str) -> Any:
    """The model's names, imported from :mod:`uvms_opt.model` on first use."""
    if name in _LAZY:
        return getattr(import_module(".model", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

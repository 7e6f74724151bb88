"""uvms_opt: motion planning and coordinated control of underwater vehicle-manipulator systems."""

from importlib.metadata import PackageNotFoundError, version

from .exceptions import ConfigError, DimensionError, ParameterError, UvmsError
from .model import ModelOptions, UVMSModel, UVMSParameters, load_model, load_parameters

try:
    __version__ = version("uvms-opt")
except PackageNotFoundError:  # pragma: no cover - source tree without install
    __version__ = "0+unknown"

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

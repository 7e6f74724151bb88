"""The scripts of analysis/ as modules, for the tests (they are not in the package)."""

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

ANALYSIS = Path(__file__).resolve().parents[1] / "analysis"


def analysis_module(name: str) -> ModuleType:
    """``analysis/<name>.py`` imported once per process as module ``name``.

    Kept in ``sys.modules`` before it runs: its dataclasses look their module up.
    """
    mod = sys.modules.get(name)
    if mod is not None:
        return mod
    spec = importlib.util.spec_from_file_location(name, ANALYSIS / f"{name}.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod

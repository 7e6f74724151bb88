"""What a scenario's ``model`` key names, and what its table records of the UVMS.

A scenario's UVMS is the parameters given from Python, the parameter file its
``model`` key names, or the paper's system. A saved run records the file's
absolute path and sha256, or the digest of parameters given from Python, so
that repeating it re-reads the same model or refuses in one line
(docs/model.md §11, "Another arm, and what a record holds of the model").
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..exceptions import ConfigError, ParameterError
from ..model.parameters import UVMSParameters, load_parameters, parameters_digest
from ..model.uvms import UVMSModel

__all__ = ["model_record", "recorded_joints", "resolve_parameters"]


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def model_record(parameters: UVMSParameters, path: str | Path | None = None) -> dict[str, Any]:
    """What a scenario table records of its UVMS (``{}`` for the paper's system).

    With ``path`` (the file the parameters were read from):
    ``{"model": {"kind": "file", "path": <absolute>, "sha256": <of its bytes>, "n_joints": n}}``;
    without: ``{"model": {"kind": "given", "sha256": <parameters_digest>, "n_joints": n}}``,
    or nothing when the parameters are the paper's exactly (``n_joints`` sizes the
    record's check before the model is read).
    """
    n = parameters.manipulator.n_joints
    if path is not None:
        p = Path(path).resolve()
        return {"model": {"kind": "file", "path": str(p), "sha256": _sha256(p), "n_joints": n}}
    digest = parameters_digest(parameters)
    if digest == _paper_digest():
        return {}
    return {"model": {"kind": "given", "sha256": digest, "n_joints": n}}


_PAPER_DIGEST: list[str] = []


def _paper_digest() -> str:
    if not _PAPER_DIGEST:
        _PAPER_DIGEST.append(parameters_digest(load_parameters()))
    return _PAPER_DIGEST[0]


def resolve_parameters(
    d: Mapping[str, Any], given: UVMSParameters | UVMSModel | None
) -> tuple[UVMSParameters, dict[str, Any]]:
    """The UVMS of a scenario table and what its table records of it (:func:`model_record`).

    ``given`` (parameters from Python) wins over the ``model`` key; a record of
    given parameters needs them again, and they must be the ones recorded.
    """
    entry = d.get("model")
    recorded = entry if isinstance(entry, Mapping) else None
    if given is not None:
        params = given.params if isinstance(given, UVMSModel) else given
        if not isinstance(params, UVMSParameters):
            raise ParameterError(
                "parameters",
                f"expected UVMSParameters or a UVMSModel, got {type(given).__name__}",
            )
        if recorded is not None and recorded.get("kind") == "given":
            digest = parameters_digest(params)
            if digest != recorded.get("sha256"):
                raise ParameterError(
                    "model", f"the parameters given are not the ones recorded (sha256 "
                    f"{digest[:12]}…, recorded {str(recorded.get('sha256'))[:12]}…)",
                )  # fmt: skip
        return params, model_record(params)
    if entry is None:
        return load_parameters(), {}
    if isinstance(entry, str):
        if not entry:
            raise ParameterError("model", "expected the path of a parameter file, got ''")
        if not Path(entry).is_file():
            raise ParameterError("model", f"{entry!r} is not a file")
        params = _read_parameters(entry)
        return params, model_record(params, entry)
    if recorded is None:
        raise ParameterError(
            "model", f"expected the path of a parameter file or a model record, got {entry!r}"
        )
    kind = recorded.get("kind")
    if kind == "given":
        raise ParameterError(
            "model",
            "'given': this run's UVMS was passed from Python (parameters sha256 "
            f"{str(recorded.get('sha256'))[:12]}…); the record holds their digest only: "
            "repeat it with load(record, parameters=<the UVMSParameters>)",
        )
    if kind != "file" or not isinstance(recorded.get("path"), str):
        raise ParameterError(
            "model", f'expected {{kind = "file", path, sha256}} or {{kind = "given", sha256}}, '
            f"got {dict(recorded)!r}",
        )  # fmt: skip
    path = Path(recorded["path"])
    if not path.is_file():
        raise ParameterError("model", f"{str(path)!r} (recorded) is not a file")
    sha = _sha256(path)
    if "sha256" in recorded and sha != recorded["sha256"]:
        raise ParameterError(
            "model", f"{path} changed since the run was recorded (sha256 {sha[:12]}…, "
            f"recorded {str(recorded['sha256'])[:12]}…): restore it, or pass its "
            "parameters: load(record, parameters=p)",
        )  # fmt: skip
    params = _read_parameters(path)
    return params, model_record(params, path)


def _read_parameters(path: str | Path) -> UVMSParameters:
    """The parameter file a scenario's ``model`` names; its errors say which file.

    Raises
    ------
    ParameterError
        Field ``model``, one line: ``model: <path>: <field>: <what is wrong>`` (a
        :class:`ConfigError` for a file that cannot be read as TOML). Before, the
        parameter field alone (``environment: missing field``) read like the
        scenario's own.
    """
    try:
        return load_parameters(path)
    except ParameterError as exc:
        cls = ConfigError if isinstance(exc, ConfigError) else ParameterError
        inner = f"{exc.field}: {exc.message}" if exc.field != str(path) else exc.message
        raise cls("model", f"{path}: {inner}") from None


def recorded_joints(scenario: Mapping[str, Any]) -> int:
    """The joint count a record's ``model`` states (3, the paper's, without one)."""
    entry = scenario.get("model")
    n = entry.get("n_joints", 3) if isinstance(entry, Mapping) else 3
    return n if isinstance(n, int) and not isinstance(n, bool) and 0 <= n <= 64 else 3

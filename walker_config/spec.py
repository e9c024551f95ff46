"""The parameter-spec framework: one table per frozen dataclass drives the YAML checks, the ROS
parameter descriptors (walker_ros.node) and the refused live sets, each with a reason.

A field is declared with :func:`spec` (default, unit, description, range); :func:`from_mapping` builds the
dataclass from a mapping and :func:`load_yaml` from a file, raising :class:`ParamError` that names the
file and the key: ``ParamError: params/robot.yaml: m_p_kg: must be > 0, got -1.0``. An unknown key is an
error (a typo must not silently fall back to a default).

This module imports only the standard library; PyYAML is imported inside :func:`load_yaml`, so the
control-law modules of ``gait/`` that declare their parameters with it stay free of it.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import field
from pathlib import Path
from typing import Any, TypeVar

__all__ = ["ParamError", "from_mapping", "load_yaml", "param_specs", "spec", "unwrap_ros_params"]


class ParamError(ValueError):
    """A parameter file or mapping holds an unknown key, a wrong type or a non-physical value."""


def spec(default: Any, unit: str, doc: str, *, lo: float | None = None, hi: float | None = None,
         lo_open: bool = False, choices: tuple[str, ...] | None = None) -> Any:
    """A dataclass field with its unit, description and admissible range (``lo``/``hi`` inclusive
    unless ``lo_open``)."""
    return field(default=default, metadata={"unit": unit, "doc": doc, "lo": lo, "hi": hi,
                                            "lo_open": lo_open, "choices": choices})


def _check_field(f: dataclasses.Field, value: Any) -> Any:
    """Type-check and range-check one value; return it converted to the field's type."""
    default = f.default
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ParamError(f"must be true or false, got {value!r}")
        return value
    if isinstance(default, str):
        if not isinstance(value, str):
            raise ParamError(f"must be a string, got {value!r}")
        choices = f.metadata.get("choices")
        if choices and value not in choices:
            raise ParamError(f"must be one of {', '.join(choices)}, got {value!r}")
        return value
    # numeric
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ParamError(f"must be a number ({f.metadata.get('unit', '')}), got {value!r}")
    value = type(default)(value) if isinstance(default, float) else value
    if isinstance(default, int) and not isinstance(value, int):
        raise ParamError(f"must be an integer, got {value!r}")
    if not math.isfinite(value):
        raise ParamError(f"must be finite, got {value!r}")
    lo, hi = f.metadata.get("lo"), f.metadata.get("hi")
    if lo is not None:
        if f.metadata.get("lo_open") and not value > lo:
            raise ParamError(f"must be > {lo}, got {value!r}")
        if not value >= lo:
            raise ParamError(f"must be >= {lo}, got {value!r}")
    if hi is not None and not value <= hi:
        raise ParamError(f"must be <= {hi}, got {value!r}")
    return value


_P = TypeVar("_P")


def param_specs(cls: type) -> dict[str, Mapping[str, Any]]:
    """Field name -> {default, unit, doc, lo, hi, choices}: for docs and ROS parameter descriptors."""
    return {f.name: {"default": f.default, **f.metadata} for f in dataclasses.fields(cls)}


def from_mapping(cls: type[_P], data: Mapping[str, Any] | None, source: str = "<mapping>") -> _P:
    """Build ``cls`` from a mapping; missing keys keep their defaults.

    Raises ParamError naming ``source`` and the key for an unknown key, a wrong type or an out-of-range
    value.
    """
    data = {} if data is None else data
    if not isinstance(data, Mapping):
        raise ParamError(f"{source}: expected a mapping of parameter names to values, "
                         f"got {type(data).__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    kwargs = {}
    for key, value in data.items():
        if key not in fields:
            close = [n for n in fields if n.split("_")[0] == str(key).split("_")[0]]
            hint = f" (did you mean {', '.join(close)}?)" if close else ""
            raise ParamError(f"{source}: unknown key {key!r} for {cls.__name__}{hint}")
        try:
            kwargs[key] = _check_field(fields[key], value)
        except ParamError as err:
            raise ParamError(f"{source}: {key}: {err}") from None
    try:
        return cls(**kwargs)
    except ParamError as err:
        raise ParamError(f"{source}: {err}") from None


def load_yaml(cls: type[_P], path: str | Path, section: str | None = None) -> _P:
    """Load ``cls`` from a YAML file (optionally from one top-level ``section``)."""
    import yaml  # PyYAML: the only non-stdlib import of this module, kept local

    path = Path(path)
    try:
        text = path.read_text()
    except OSError as err:
        raise ParamError(f"{path}: cannot read parameter file: {err.strerror}") from err
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise ParamError(f"{path}: not valid YAML: {err}") from err
    if section is not None:
        if not isinstance(data, Mapping) or section not in data:
            raise ParamError(f"{path}: missing top-level section {section!r}")
        data = data[section]
    return from_mapping(cls, unwrap_ros_params(data), str(path))


def unwrap_ros_params(data: Any) -> Any:
    """Accept the ROS 2 params-file layout ``{"/**": {"ros__parameters": {...}}}`` (or one node name
    in place of ``/**``), so one YAML file serves both ``--params-file`` and the ROS-free tools."""
    if isinstance(data, Mapping) and len(data) == 1:
        (inner,) = data.values()
        if isinstance(inner, Mapping) and set(inner) == {"ros__parameters"}:
            return inner["ros__parameters"]
    return data

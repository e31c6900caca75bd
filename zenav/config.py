"""Typed configuration: dataclasses loaded from YAML and validated at start-up.

Every parameter of the project lives in a YAML file under ``config/``; code reads it through a
dataclass whose fields carry their units in comments or docstrings. :func:`from_dict` refuses
unknown keys, missing required keys and values of the wrong type, raising
:class:`~zenav.errors.ConfigError` with the file and the dotted field path.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

import yaml

from zenav.errors import ConfigError

T = TypeVar("T")

#: Project root: the folder holding ``config/``, ``launch/`` and ``models/``.
ROOT = Path(__file__).resolve().parent.parent


def git_commit(default: str = "unknown") -> str:
    """The project's short commit hash, or ``default`` outside a git checkout."""
    import subprocess

    try:
        out = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=5,
        )
        return out.stdout.strip() or default
    except (OSError, subprocess.SubprocessError):
        return default


def project_path(path: str | Path) -> Path:
    """Resolve ``path``: as given if it exists or is absolute, else relative to the project root."""
    p = Path(path)
    if p.is_absolute() or p.exists():
        return p
    return ROOT / p


def read_yaml(path: str | Path, err: type[ConfigError] = ConfigError) -> Any:
    """Read one YAML document, turning I/O and syntax problems into ``err``."""
    p = project_path(path)
    try:
        text = p.read_text()
    except OSError as e:
        raise err(str(path), "", f"cannot read file ({e.strerror or e})") from e
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise err(str(path), "", f"not valid YAML: {e}") from e


def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", None) or str(tp).replace("typing.", "")


def _convert(tp: Any, value: Any, source: str, field: str, err: type[ConfigError]) -> Any:
    """Check ``value`` against the annotation ``tp`` and convert it (lists to tuples etc.)."""
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if tp is Any:
        return value
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        errors = []
        for a in args:
            if a is type(None):
                continue
            try:
                return _convert(a, value, source, field, err)
            except ConfigError as e:
                errors.append(e.reason)
        raise err(source, field, "; ".join(errors))
    if origin is typing.Literal:
        if value not in args:
            raise err(source, field, f"must be one of {list(args)}, got {value!r}")
        return value
    if dataclasses.is_dataclass(tp) and isinstance(tp, type):
        return from_dict(tp, value, source, field, err)
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        try:
            return tp(value)
        except ValueError:
            raise err(
                source, field, f"must be one of {[m.value for m in tp]}, got {value!r}"
            ) from None
    if origin in (tuple, list):
        if not isinstance(value, list | tuple):
            raise err(source, field, f"must be a list, got {type(value).__name__}")
        if origin is tuple and args and args[-1] is not Ellipsis:
            if len(value) != len(args):
                raise err(source, field, f"must have {len(args)} items, got {len(value)}")
            items = [
                _convert(a, v, source, f"{field}[{i}]", err)
                for i, (a, v) in enumerate(zip(args, value, strict=True))
            ]
        else:
            a = args[0] if args else Any
            items = [_convert(a, v, source, f"{field}[{i}]", err) for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if origin is dict:
        if not isinstance(value, Mapping):
            raise err(source, field, f"must be a mapping, got {type(value).__name__}")
        kt, vt = args if args else (Any, Any)
        return {
            _convert(kt, k, source, f"{field}.{k}", err): _convert(
                vt, v, source, f"{field}.{k}", err
            )
            for k, v in value.items()
        }
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise err(source, field, f"must be a number, got {value!r}")
        if not math.isfinite(value):
            raise err(source, field, f"must be finite, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise err(source, field, f"must be an integer, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise err(source, field, f"must be true or false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise err(source, field, f"must be a string, got {value!r}")
        return value
    raise err(source, field, f"unsupported config type {_type_name(tp)}")


def from_dict(
    cls: type[T],
    data: Any,
    source: str = "<config>",
    prefix: str = "",
    err: type[ConfigError] = ConfigError,
) -> T:
    """Build the dataclass ``cls`` from a mapping, validating every field.

    Raises:
        ConfigError (or ``err``): naming ``source`` and the dotted field path.
    """
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise err(source, prefix, f"must be a mapping, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(map(str, data)) - set(fields))
    if unknown:
        where = f"{prefix}.{unknown[0]}" if prefix else unknown[0]
        raise err(source, where, f"unknown key (known: {', '.join(sorted(fields))})")
    kwargs = {}
    for name, f in fields.items():
        path = f"{prefix}.{name}" if prefix else name
        if name in data:
            kwargs[name] = _convert(hints[name], data[name], source, path, err)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise err(source, path, "required key is missing")
    try:
        obj = cls(**kwargs)
    except (ValueError, TypeError) as e:
        raise err(source, prefix, str(e)) from e
    validate = getattr(obj, "validate", None)
    if callable(validate):
        try:
            validate()
        except ValueError as e:
            raise err(source, prefix, str(e)) from e
    return obj


def read_config(
    path: str | Path, err: type[ConfigError] = ConfigError, _seen: tuple[str, ...] = ()
) -> Any:
    """The YAML mapping of a config file, with ``base: other.yaml`` resolved: the file's keys
    override those of its base (itself read the same way; nested mappings merge key by key,
    anything else is replaced), so a variant names only what it changes."""
    data = read_yaml(path, err)
    if not isinstance(data, dict) or "base" not in data:
        return data
    base = data.pop("base")
    if not isinstance(base, str):
        raise err(str(path), "base", f"expected a config file path, got {base!r}")
    here = str(project_path(path).resolve())
    if here in _seen:
        raise err(str(path), "base", "the chain of bases comes back to this file")
    parent = read_config(base, err, (*_seen, here))
    if not isinstance(parent, dict):
        raise err(str(path), "base", f"{base} is not a mapping")
    return _merged(parent, data)


def _merged(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in over.items():
        out[k] = _merged(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def load(cls: type[T], path: str | Path, err: type[ConfigError] = ConfigError) -> T:
    """Load the dataclass ``cls`` from the YAML file ``path`` (``base:`` as :func:`read_config`)."""
    return from_dict(cls, read_config(path, err), str(path), "", err)


def to_dict(obj: Any) -> Any:
    """The plain-data form of a config dataclass (enums as values, tuples as lists)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, enum.Enum):
        return obj.value
    if isinstance(obj, list | tuple):
        return [to_dict(v) for v in obj]
    if isinstance(obj, dict):
        return {k: to_dict(v) for k, v in obj.items()}
    return obj


def config_hash(obj: Any) -> str:
    """A short stable hash of a config's effective values (for model metadata)."""
    import hashlib
    import json

    blob = json.dumps(to_dict(obj), sort_keys=True).encode()
    return hashlib.sha256(blob).hexdigest()[:16]

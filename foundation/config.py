"""Frozen-dataclass configuration: strict overrides, (de)serialisation, presets.

Every environment, agent and experiment of hiqarl has one frozen dataclass config. This module is
the only place that turns strings (command-line ``key=value`` overrides) or dicts (a saved
``config.json``) into such configs, and it refuses keys that do not exist, naming the allowed ones.
"""
from __future__ import annotations

import dataclasses
import json
import types
import typing
from typing import Any, Mapping, TypeVar

from foundation.errors import ConfigError

T = TypeVar("T")


def _field_types(cls: type) -> dict[str, Any]:
    hints = typing.get_type_hints(cls)
    return {f.name: hints[f.name] for f in dataclasses.fields(cls)}


def _coerce(value: Any, typ: Any, key: str) -> Any:
    """Convert ``value`` (a string from the command line, or a JSON value) to ``typ``."""
    origin = typing.get_origin(typ)
    if origin in (typing.Union, types.UnionType):  # Optional[X]: None, or an X
        options = [a for a in typing.get_args(typ) if a is not type(None)]
        if value is None or (isinstance(value, str) and value.strip().lower() in ("none", "null")):
            if len(options) < len(typing.get_args(typ)):
                return None
            raise ConfigError(f"{key}={value!r} must not be empty")
        if len(options) == 1:
            return _coerce(value, options[0], key)
        return value
    if dataclasses.is_dataclass(typ):
        if isinstance(value, Mapping):
            return from_dict(typ, value, prefix=key + ".")
        raise ConfigError(f"{key}: expected a mapping for {typ.__name__}, got {value!r}")
    if origin is typing.Literal:
        allowed = typing.get_args(typ)
        if value not in allowed:
            raise ConfigError(f"{key}={value!r} is not allowed; allowed values: {list(allowed)}")
        return value
    if origin is tuple:
        args = typing.get_args(typ)
        if isinstance(value, str):
            parts = [p for p in value.strip("()[] ").split(",") if p.strip()]
        else:
            parts = list(value)
        item_type = args[0] if args else float
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(p, item_type, key) for p in parts)
        if len(parts) != len(args):
            raise ConfigError(f"{key}={value!r}: expected {len(args)} values")
        return tuple(_coerce(p, a, key) for p, a in zip(parts, args))
    if typ is bool:
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.lower() in ("true", "1", "yes", "false", "0", "no"):
            return value.lower() in ("true", "1", "yes")
        raise ConfigError(f"{key}={value!r} is not a boolean (true/false)")
    if typ is int:
        if isinstance(value, bool):
            raise ConfigError(f"{key}={value!r} is not an integer")
        try:
            as_float = float(value)
        except (TypeError, ValueError):
            raise ConfigError(f"{key}={value!r} is not an integer") from None
        if not as_float.is_integer():
            raise ConfigError(f"{key}={value!r} is not an integer")
        return int(as_float)
    if typ is float:
        try:
            out = float(value)
        except (TypeError, ValueError):
            raise ConfigError(f"{key}={value!r} is not a number") from None
        if out != out:  # NaN
            raise ConfigError(f"{key}={value!r} is not a number")
        return out
    if typ is str:
        return str(value)
    return value


def from_dict(cls: type[T], data: Mapping[str, Any], prefix: str = "") -> T:
    """Build ``cls`` from a stored (possibly nested) dict; unknown keys raise
    :class:`ConfigError`. A missing key takes the value the class's ``STORED_WITHOUT`` names
    for it (what runs stored before the field existed used), else the field's default."""
    types = _field_types(cls)
    # a field added after runs were stored: a stored config without it ran with this value
    data = {**getattr(cls, "STORED_WITHOUT", {}), **data}
    unknown = sorted(set(data) - set(types))
    if unknown:
        raise ConfigError(
            f"unknown config key(s) {[prefix + k for k in unknown]} for {cls.__name__}; "
            f"allowed: {sorted(prefix + k for k in types)}")
    kwargs = {k: _coerce(v, types[k], prefix + k) for k, v in data.items()}
    return _validated(cls(**kwargs))


def to_dict(cfg: Any) -> dict[str, Any]:
    """A JSON-ready nested dict of a config."""
    out = dataclasses.asdict(cfg)
    return json.loads(json.dumps(out))


def _validated(cfg: T) -> T:
    """Run ``validate()`` of ``cfg`` and of every nested config."""
    for f in dataclasses.fields(cfg):
        value = getattr(cfg, f.name)
        if dataclasses.is_dataclass(value):
            _validated(value)
    check = getattr(cfg, "validate", None)
    if callable(check):
        check()
    return cfg


def all_keys(cfg: Any, prefix: str = "") -> list[str]:
    """Every dotted key of a (nested) config."""
    keys = []
    for f in dataclasses.fields(cfg):
        value = getattr(cfg, f.name)
        if dataclasses.is_dataclass(value):
            keys.extend(all_keys(value, prefix + f.name + "."))
        else:
            keys.append(prefix + f.name)
    return keys


def override(cfg: T, overrides: Mapping[str, Any]) -> T:
    """Return ``cfg`` with dotted-key overrides applied (``{"ppo.lr": "1e-4"}``).

    Only keys that exist may be overridden; values are converted to the field's type.
    """
    for key, value in overrides.items():
        cfg = _override_one(cfg, key.split("."), value, key)
    return _validated(cfg)


def _override_one(cfg: Any, path: list[str], value: Any, full_key: str) -> Any:
    types = _field_types(type(cfg))
    head = path[0]
    if head not in types:
        raise ConfigError(f"unknown config key {full_key!r}; allowed: {all_keys(cfg)}")
    if len(path) == 1:
        if dataclasses.is_dataclass(types[head]):
            raise ConfigError(f"{full_key!r} is a section; override one of its keys, e.g. "
                              f"{full_key}.{all_keys(getattr(cfg, head))[0]}")
        return dataclasses.replace(cfg, **{head: _coerce(value, types[head], full_key)})
    sub = getattr(cfg, head)
    if not dataclasses.is_dataclass(sub):
        raise ConfigError(f"unknown config key {full_key!r}; allowed: {all_keys(cfg)}")
    return dataclasses.replace(cfg, **{head: _override_one(sub, path[1:], value, full_key)})


def parse_overrides(items: list[str]) -> dict[str, str]:
    """Turn ``["a.b=1", "c=x"]`` into a dict; a malformed item raises :class:`ConfigError`."""
    out = {}
    for item in items:
        if "=" not in item:
            raise ConfigError(f"override {item!r} is not of the form key=value")
        key, value = item.split("=", 1)
        out[key.strip()] = value.strip()
    return out


def require(condition: bool, message: str) -> None:
    """Raise :class:`ConfigError` with ``message`` unless ``condition`` holds."""
    if not condition:
        raise ConfigError(message)


def parse_seed(text: str) -> int:
    """A seed given on the command line: a non-negative integer written as one."""
    try:
        seed = int(text)
    except ValueError:
        raise ConfigError(f"seed {text!r} is not a non-negative integer") from None
    if seed < 0 or str(seed) != text.strip():
        raise ConfigError(f"seed {text!r} is not a non-negative integer")
    return seed

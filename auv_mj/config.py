"""Configuration as data: TOML tables into frozen dataclasses, with ``--set KEY=VALUE`` overrides.

`build` turns a mapping into a (nested) frozen dataclass and rejects unknown keys and values of the
wrong type with a `ConfigError` that names the source (file or ``--set``) and the dotted key. Range
checks live in each dataclass's ``__post_init__`` (raising `ConfigError` with the key), so a value
is validated the same way whether it comes from a file, an override or code.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import numbers
import tomllib
import types
import typing
from collections.abc import Mapping
from typing import Any

from auv_mj.errors import ConfigError

__all__ = ["build", "apply_overrides", "parse_override", "to_dict", "check_range", "read_toml", "named_file",
           "check_int", "check_real"]


def read_toml(path) -> dict:
    """Parse a TOML file; a missing, unreadable or malformed file is a ConfigError naming it."""
    from pathlib import Path

    path = Path(path)
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError("file not found", source=str(path)) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"cannot read ({exc})", source=str(path)) from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"TOML syntax error: {exc}", source=str(path)) from None


def named_file(name_or_path, directory, kind: str, key: str):
    """A built-in ``<directory>/<name>.toml`` by name, or a path (anything ending in .toml or
    existing). Returns (path, is_builtin)."""
    from pathlib import Path

    text = str(name_or_path)
    path = Path(text)
    if text.endswith(".toml") or path.exists():
        return path, False
    names = sorted(p.stem for p in Path(directory).glob("*.toml"))
    if text not in names:
        raise ConfigError(f"unknown {kind} '{text}' (built in: {', '.join(names)}; or a .toml path)", key=key)
    return Path(directory) / f"{text}.toml", True


def check_range(key: str, value, lo=None, hi=None, *, lo_open=False, hi_open=False, unit: str = "") -> None:
    """Raise ConfigError unless lo <= value <= hi (with open ends as asked), naming `key`."""
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if ok and lo is not None:
        ok = value > lo if lo_open else value >= lo
    if ok and hi is not None:
        ok = value < hi if hi_open else value <= hi
    if not ok:
        left = "(" if lo_open else "["
        right = ")" if hi_open else "]"
        rng = f"{left}{'-inf' if lo is None else lo}, {'inf' if hi is None else hi}{right}"
        raise ConfigError(f"must be in {rng}{' ' + unit if unit else ''} (got {value!r})", key=key)


def _type_name(tp) -> str:
    return getattr(tp, "__name__", str(tp))


def _convert(value, tp, key: str, source: str | None):
    """Check/convert a TOML value to annotation `tp`."""
    origin = typing.get_origin(tp)
    if tp is Any:
        return value
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(tp)
        if value is None and type(None) in args:
            return None
        errors = []
        for a in args:
            if a is type(None):
                continue
            try:
                return _convert(value, a, key, source)
            except ConfigError as exc:
                errors.append(exc)
        raise errors[0]
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, Mapping):
            raise ConfigError(f"must be a table (got {value!r})", source=source, key=key)
        return build(tp, value, source=source, prefix=key)
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"must be a number (got {value!r})", source=source, key=key)
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError(f"must be finite (got {value})", source=source, key=key)
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"must be an integer (got {value!r})", source=source, key=key)
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"must be true or false (got {value!r})", source=source, key=key)
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"must be a string (got {value!r})", source=source, key=key)
        return value
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"must be a list (got {value!r})", source=source, key=key)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(v, args[0], f"{key}[{i}]", source) for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(f"must be a list of {len(args)} values (got {len(value)})", source=source, key=key)
        return tuple(_convert(v, a, f"{key}[{i}]", source) for i, (v, a) in enumerate(zip(value, args, strict=False)))
    if origin in (dict, Mapping) or tp is dict:
        if not isinstance(value, Mapping):
            raise ConfigError(f"must be a table (got {value!r})", source=source, key=key)
        return dict(value)
    raise TypeError(f"unsupported config annotation {_type_name(tp)} at {key}")


@functools.cache
def _schema(cls) -> tuple[dict, dict]:
    """The resolved type hints and init fields of dataclass `cls`, once per class
    (`typing.get_type_hints` compiles every string annotation anew on each call: ~0.3 ms a class)."""
    return typing.get_type_hints(cls), {f.name: f for f in dataclasses.fields(cls) if f.init}


def build(cls, data: Mapping, *, source: str | None = None, prefix: str = ""):
    """Instantiate dataclass `cls` from `data`, recursively; unknown keys are errors."""
    hints, fields = _schema(cls)
    unknown = sorted(set(data) - set(fields))
    if unknown:
        where = f"{prefix}." if prefix else ""
        allowed = ", ".join(sorted(fields))
        raise ConfigError(f"unknown key{'s' if len(unknown) > 1 else ''} {', '.join(where + k for k in unknown)}"
                          f" (allowed{' in ' + prefix if prefix else ''}: {allowed})", source=source)
    kwargs = {}
    for name, value in data.items():
        key = f"{prefix}.{name}" if prefix else name
        kwargs[name] = _convert(value, hints[name], key, source)
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        if source and not exc.source:
            raise ConfigError(exc.reason, source=source, key=exc.key) from None
        raise


def to_dict(obj) -> Any:
    """A (nested) dataclass as plain data (tuples as lists), e.g. for ``metrics.json``."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, Mapping):
        return {k: to_dict(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_dict(v) for v in obj]
    return obj


def parse_override(text: str) -> tuple[list[str], Any]:
    """``"a.b.c=VALUE"`` -> (["a", "b", "c"], value), VALUE parsed as a TOML value (bare words are
    strings, so ``--set controller.name=smc`` works without quotes)."""
    if "=" not in text:
        raise ConfigError(f"expects KEY=VALUE (got {text!r})")
    key, raw = text.split("=", 1)
    key = key.strip()
    if not key or any(not part for part in key.split(".")):
        raise ConfigError(f"bad key {key!r} (expected dotted names, e.g. controller.gains.k_p)")
    raw = raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        if raw and all(ch.isalnum() or ch in "-_./" for ch in raw):
            value = raw  # a bare word
        else:
            raise ConfigError(f"{key}: cannot parse value {raw!r} (use TOML syntax, e.g. 1.5, true, "
                              f"\"text\", [1, 2])") from None
    return key.split("."), value


def apply_overrides(data: dict, overrides: list[str]) -> dict:
    """Return a deep copy of `data` with each ``KEY=VALUE`` override applied (dotted keys)."""
    import copy

    out = copy.deepcopy(data)
    for text in overrides:
        parts, value = parse_override(text)
        node = out
        for part in parts[:-1]:
            nxt = node.get(part)
            if nxt is None:
                nxt = node[part] = {}
            elif not isinstance(nxt, dict):
                raise ConfigError(f"{'.'.join(parts)}: '{part}' is not a table")
            node = nxt
        node[parts[-1]] = value
    return out

def check_int(value: Any, name: str, minimum: int) -> int:
    """Return `value` as an int, or raise ConfigError if it is not an integer >= `minimum`."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
        raise ConfigError(f"{name} must be an integer >= {minimum} (got {value!r})")
    return int(value)


def check_real(value: Any, name: str, low: float, high: float, *, low_open: bool = False) -> float:
    """Return `value` as a float in ``[low, high]`` (``(low, high]`` if `low_open`)."""
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)
    if ok:
        ok = (value > low if low_open else value >= low) and value <= high  # pyright: ignore[reportOperatorIssue]
    if not ok:
        rng = f"{'(' if low_open else '['}{low}, {high}]"
        raise ConfigError(f"{name} must be a number in {rng} (got {value!r})")
    return float(value)

"""Typed driver parameters built from config tables.

A driver declares its parameters as a frozen dataclass; :func:`build_params` checks a TOML table
against it (unknown keys, missing keys, wrong types, nested tables) and says exactly where a value
is wrong. Types are never guessed from strings (one of python-can's users' complaints).
"""

from __future__ import annotations

import dataclasses
import enum
import types
import typing
from collections.abc import Mapping
from typing import Any, Literal, TypeVar, Union, get_args, get_origin, get_type_hints

T = TypeVar("T")


class ParamError(Exception):
    """A value does not fit the declared type; ``key`` is the dotted path to it."""

    def __init__(self, key: str, message: str) -> None:
        self.key = key
        self.message = message
        super().__init__(f"{key}: {message}")


def build_params(cls: type[T], table: Mapping[str, Any], prefix: str = "") -> T:
    """Build the dataclass ``cls`` from ``table``; raise :class:`ParamError` naming the key."""
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"{cls!r} is not a dataclass")
    hints = get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    for key in table:
        if key not in fields:
            known = ", ".join(sorted(fields)) or "none"
            raise ParamError(prefix + key, f"unknown key (known keys: {known})")
    values: dict[str, Any] = {}
    for name, f in fields.items():
        if name in table:
            values[name] = _convert(hints[name], table[name], prefix + name)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ParamError(prefix + name, "required key is missing")
    try:
        return cls(**values)
    except (ValueError, TypeError) as exc:
        raise ParamError(prefix.rstrip(".") or cls.__name__, str(exc)) from exc


def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", None) or str(tp).replace("typing.", "")


def _describe(value: Any) -> str:
    return f"{type(value).__name__} {value!r}"


def _convert(tp: Any, value: Any, key: str) -> Any:
    origin = get_origin(tp)
    if tp is Any:
        return value
    if origin is Union or origin is types.UnionType:
        options = get_args(tp)
        if value is None and type(None) in options:
            return None
        errors = []
        for option in options:
            if option is type(None):
                continue
            try:
                return _convert(option, value, key)
            except ParamError as exc:
                errors.append(exc.message)
        raise ParamError(key, " or ".join(errors))
    if origin is Literal:
        allowed = get_args(tp)
        if value not in allowed:
            raise ParamError(key, f"must be one of {', '.join(repr(a) for a in allowed)}, got {value!r}")
        return value
    if origin in (list, tuple, typing.Sequence) or tp in (list, tuple):
        if not isinstance(value, list | tuple):
            raise ParamError(key, f"expected an array, got {_describe(value)}")
        args = get_args(tp)
        if origin is tuple and args and args[-1] is not Ellipsis:
            if len(value) != len(args):
                raise ParamError(key, f"expected an array of {len(args)} items, got {len(value)}")
            return tuple(_convert(a, v, f"{key}[{i}]") for i, (a, v) in enumerate(zip(args, value, strict=True)))
        item = args[0] if args else Any
        items = [_convert(item, v, f"{key}[{i}]") for i, v in enumerate(value)]
        return tuple(items) if origin is tuple or tp is tuple else items
    if origin in (dict, Mapping) or tp is dict:
        if not isinstance(value, Mapping):
            raise ParamError(key, f"expected a table, got {_describe(value)}")
        args = get_args(tp)
        vt = args[1] if args else Any
        return {str(k): _convert(vt, v, f"{key}.{k}") for k, v in value.items()}
    from_table = getattr(tp, "from_params_table", None)
    if isinstance(tp, type) and callable(from_table):
        # A type whose keys are only known at run time (the DMS's registered behaviours) parses
        # its own table: ``from_params_table(value, key)`` raises ParamError naming the key.
        return from_table(value, key)
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, Mapping):
            raise ParamError(key, f"expected a table, got {_describe(value)}")
        return build_params(typing.cast(type, tp), value, prefix=key + ".")
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        try:
            return tp(value)
        except ValueError:
            names = ", ".join(repr(m.value) for m in tp)
            raise ParamError(key, f"must be one of {names}, got {value!r}") from None
    if tp is bool:
        if not isinstance(value, bool):
            raise ParamError(key, f"expected true or false, got {_describe(value)}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParamError(key, f"expected an integer, got {_describe(value)}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ParamError(key, f"expected a number, got {_describe(value)}")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise ParamError(key, f"expected a string, got {_describe(value)}")
        return value
    if isinstance(tp, type):
        if isinstance(value, tp):
            return value
        raise ParamError(key, f"expected {_type_name(tp)}, got {_describe(value)}")
    raise ParamError(key, f"unsupported parameter type {_type_name(tp)}")

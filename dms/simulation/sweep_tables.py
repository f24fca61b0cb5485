"""The ``[dms]``/``[sim]`` tables a sweep varies: dotted paths into them, their check by the robot
config's own parser, the parameters they resolve to, and the key of a run.

A path (``"dms.phases[0].alpha"``) names a key in the tables; :func:`set_path` sets it, filling an
array item or mapping entry the tables do not have from its default, so the rest of it keeps the
paper's numbers. :func:`section_config` builds the tables with the registered Params dataclasses
(the same parser and ranges as a robot config file), so a setting a robot would refuse is refused
here too, in the same words. :func:`run_key` hashes how a run's parameters differ from the defaults.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import re
from collections.abc import Mapping, Sequence
from typing import Any

from mini_hw.config import SECTIONS_GROUP, RobotConfig
from mini_hw.errors import ConfigError
from mini_hw.registry import import_entry_point

TABLES = ("dms", "sim")
"""The config tables a sweep may vary."""
KEY_VERSION = 1
"""Part of every run's key: raised when a run's result would change for the same settings."""

_SEGMENT = re.compile(r"([A-Za-z_][A-Za-z0-9_+-]*)((?:\[\d+\])*)$")


class SpecError(ValueError):
    """A spec mistake: the message names the file, the table and the key."""


def resolved_params(tables: Mapping[str, Any], source: str) -> tuple[Any, Any]:
    """The ``DmsParams`` and ``SimParams`` a run of ``tables`` uses (the paper's actions, as ``mini sim paper``)."""
    from dms.simulation.experiment import config_params

    return config_params(section_config(tables, source))


def run_key(params: tuple[Any, Any], seed: int, perception: str) -> str:
    """The key of a run: a hash of how its parameters differ from the defaults (every number of
    ``[dms]`` and ``[sim]`` compared: ``gamma = 0.8`` written out or left to the default is the
    same run, and a parameter added later with a default that keeps the old behaviour leaves the
    keys of earlier runs as they were), its user profile, seed and perception."""
    dms, sim = params
    base_dms, base_sim = _default_params()
    diff = {"dms": _diff(_plain(dms), _plain(base_dms)), "sim": _diff(_plain(sim), _plain(base_sim))}
    blob = json.dumps({"v": KEY_VERSION, "diff": diff, "profile": sim.profile, "seed": seed, "perception": perception},
                      sort_keys=True, separators=(",", ":"), default=repr)  # fmt: skip
    return hashlib.sha256(blob.encode()).hexdigest()[:24]


@functools.cache
def _default_params() -> tuple[Any, Any]:
    return resolved_params({}, "<defaults>")


def _diff(value: Any, default: Any) -> Any:
    """The parts of ``value`` (plain tables) that differ from ``default``; ``{}`` when none."""
    if isinstance(value, dict) and isinstance(default, dict):
        out = {}
        for k, v in value.items():
            if k not in default:
                out[k] = v
            elif v != default[k]:
                out[k] = _diff(v, default[k])
        for k in default:
            if k not in value:
                out[k] = None
        return out
    return value


def check_tables(tables: Mapping[str, Any], source: str, what: str) -> None:
    """Refuse tables the robot config's parser refuses (one line: the setting, the table, the key)."""
    try:
        section_config(tables, source)
    except ConfigError as exc:
        raise SpecError(f"{exc} (setting {what})") from None


def section_config(tables: Mapping[str, Any], source: str) -> RobotConfig:
    """The ``[dms]``/``[sim]`` tables as a :class:`~mini_hw.config.RobotConfig` (no devices), each
    built by its registered Params class through :meth:`RobotConfig.section`, the parser and ranges
    of a robot config file (ConfigError naming the file, the table and the key)."""
    for name in tables:
        if name not in TABLES:
            raise ConfigError(f"not a table a sweep varies (known: {', '.join(TABLES)})", file=source, key=name)
        if not isinstance(tables[name], Mapping):
            raise ConfigError(f"must be a table, got {type(tables[name]).__name__}", file=source, key=name)
    cfg = RobotConfig({}, {k: dict(tables[k]) for k in TABLES if k in tables}, source)
    for name in cfg.sections:
        cfg.section(name, section_class(name))
    return cfg


@functools.cache
def section_class(name: str) -> Any:
    """The Params dataclass registered for the table ``[name]`` (entry-point group ``mini_hw.sections``)."""
    return import_entry_point(SECTIONS_GROUP, name, what="table")


# -- paths -----------------------------------------------------------------------------------


def parse_path(path: str) -> list[str | int]:
    """``"dms.phases[0].alpha"`` -> ``["dms", "phases", 0, "alpha"]`` (SpecError if malformed)."""
    parts: list[str | int] = []
    for segment in path.split("."):
        m = _SEGMENT.fullmatch(segment)
        if m is None:
            raise SpecError(f"not a dotted path of names and [index]es: {path!r}")
        parts.append(m.group(1))
        parts.extend(int(i) for i in re.findall(r"\[(\d+)\]", m.group(2)))
    if parts[0] not in TABLES or len(parts) < 2:
        raise SpecError(f"a path starts with {' or '.join(TABLES)} and names a key in it, got {path!r}")
    return parts


def set_path(tables: dict[str, Any], path: str, value: Any) -> None:
    """Set ``value`` at ``path`` in ``tables``, filling a missing array or mapping entry from its default."""
    parts = parse_path(path)
    default: Any = {parts[0]: _section_default(str(parts[0]))}
    node: Any = tables
    for i, part in enumerate(parts[:-1]):
        parent_default, default = default, _child(default, part)
        if isinstance(node, list):
            if not isinstance(part, int) or part >= len(node):
                raise SpecError(f"no item {part} in the array {_join(parts[:i])}")
            node = node[part]
            continue
        if not isinstance(node, dict) or isinstance(part, int):
            raise SpecError(f"{_join(parts[: i + 1])} is not a table")
        if part not in node:
            entry = i > 0 and isinstance(parent_default, Mapping) and dataclasses.is_dataclass(default)
            node[part] = _plain(default) if isinstance(parts[i + 1], int) or entry else {}
        node = node[part]
    last = parts[-1]
    if isinstance(node, list):
        if not isinstance(last, int) or last >= len(node):
            raise SpecError(f"no item {last} in the array {_join(parts[:-1])}")
        node[last] = value
    elif isinstance(node, dict) and isinstance(last, str):
        node[last] = value
    else:
        raise SpecError(f"{_join(parts[:-1])} is not a table")


def _join(parts: Sequence[str | int]) -> str:
    return "".join(f"[{p}]" if isinstance(p, int) else ("." if i else "") + p for i, p in enumerate(parts))


def _section_default(name: str) -> Any:
    try:
        return section_class(name)()
    except Exception:  # noqa: BLE001 - no default known: paths start from empty tables
        return None


def _child(default: Any, part: str | int) -> Any:
    if default is None:
        return None
    try:
        if isinstance(part, int):
            return default[part] if isinstance(default, Sequence) and part < len(default) else None
        if isinstance(default, Mapping):
            return default.get(part)
        return getattr(default, part, None)
    except Exception:  # noqa: BLE001 - a default we cannot walk: start from an empty table
        return None


def _plain(value: Any) -> Any:
    """A default value as TOML-like tables (None fields left out: they are the defaults)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)
                if getattr(value, f.name) is not None}  # fmt: skip
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    return {} if value is None else value

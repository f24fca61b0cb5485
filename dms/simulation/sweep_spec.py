"""The spec of ``mini sim sweep SPEC.toml``: what to vary, over which seeds, learners and users.

A spec is a TOML file::

    [sweep]
    seeds = "0-99"                  # or [0, 1, 2]
    learners = ["q", "dyna-q+"]     # optional: sets [dms.learning] algorithm
    profiles = ["student"]          # optional: sets [sim] profile
    search = "grid"                 # "grid" (default) or "random"
    samples = 20                    # random: how many settings to draw
    sample_seed = 0                 # random: the seed of the draw
    metric = "fig8"                 # what --study maximises (METRICS)
    direction = "maximize"
    config = "robot.toml"           # optional: a robot config whose [dms]/[sim] are the base

    [sweep.grid]                    # a dotted [dms]/[sim] path -> the values to try
    "dms.learning.gamma" = [0.7, 0.8, 0.9]

    [sweep.random]                  # a path -> {low, high[, log, int]} or {choices = [...]}
    "dms.phases[0].duration_min" = {low = 60, high = 600}

    [dms]                           # the base tables, exactly as in a robot config
    [sim]

Every setting (base + one value per axis + learner + profile) is checked with the robot config's
own parser (:meth:`mini_hw.config.RobotConfig.section`, the ranges of the Params dataclasses) when the
spec loads, so a bad spec is refused in one line naming the key before any run starts. A random
axis is checked at its bounds and every drawn setting again. A path into an array or a mapping
entry the base does not have (``dms.phases[0].alpha``, ``sim.profiles.never_plays.play_p``) starts
from that entry's default value, so the rest of it keeps the paper's numbers.
"""

from __future__ import annotations

import copy
import itertools
import json
import math
import random
import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from dms.simulation.sweep_tables import (
    TABLES,
    SpecError,
    check_tables,
    parse_path,
    resolved_params,
    run_key,
    set_path,
)
from mini_hw.config import load_config
from mini_hw.errors import ConfigError

__all__ = ["METRICS", "RandomAxis", "Run", "Setting", "SpecError", "SweepSpec", "load_spec", "parse_spec"]

SWEEP_KEYS = frozenset({"seeds", "learners", "profiles", "search", "samples", "sample_seed", "metric",
                        "direction", "config", "grid", "random", "perception"})  # fmt: skip
METRICS = {
    "fig8": "the policy matches Figure 8 (the rate over seeds)",
    "fig8_cells": "how many of Figure 8's 10 cells the policy has right",
    "exploration_mean": "mean wellbeing (%) of the exploration phases",
    "exploitation_mean": "mean wellbeing (%) of the exploitation phase",
    "decisions_to_final": "real decisions until the greedy policy stops changing",
}
MAX_RUNS = 10_000_000


@dataclass(frozen=True)
class RandomAxis:
    """One random axis: uniform (or log-uniform) in [low, high], integers if ``integer``, or one of ``choices``."""

    low: float = 0.0
    high: float = 0.0
    log: bool = False
    integer: bool = False
    choices: tuple[Any, ...] = ()

    def draw(self, rng: random.Random) -> Any:
        if self.choices:
            return self.choices[rng.randrange(len(self.choices))]
        if self.integer:
            return rng.randint(int(self.low), int(self.high))
        if self.log:
            return math.exp(rng.uniform(math.log(self.low), math.log(self.high)))
        return rng.uniform(self.low, self.high)

    def bounds(self) -> tuple[Any, ...]:
        """The values that check the axis at load time."""
        if self.choices:
            return self.choices
        if self.integer:
            return int(self.low), int(self.high)
        return self.low, self.high


@dataclass(frozen=True)
class Setting:
    """One point of the search: a value per axis (path -> value), in the spec's order."""

    index: int
    values: tuple[tuple[str, Any], ...]

    @property
    def label(self) -> str:
        return ", ".join(f"{k}={_fmt(v)}" for k, v in self.values) or "base"


@dataclass(frozen=True)
class Run:
    """One simulation: a setting with a learner, a user profile and a seed, and its resolved tables."""

    key: str
    setting: Setting
    learner: str
    profile: str
    seed: int
    tables: Mapping[str, Any]
    perception: str = "oracle"


@dataclass(frozen=True)
class SweepSpec:
    source: str
    seeds: tuple[int, ...]
    learners: tuple[str, ...]
    """Empty: the base's own learner (no ``algorithm`` key is set)."""
    profiles: tuple[str, ...]
    """Empty: the base's own ``[sim] profile``."""
    grid: tuple[tuple[str, tuple[Any, ...]], ...]
    random: tuple[tuple[str, RandomAxis], ...]
    samples: int
    sample_seed: int
    metric: str
    direction: str
    base: Mapping[str, Any]
    perception: str = "oracle"

    @property
    def axes(self) -> list[str]:
        return [p for p, _ in self.grid] + [p for p, _ in self.random]

    def settings(self) -> list[Setting]:
        """Every grid point (crossed with ``samples`` random draws when the spec has random axes)."""
        grid = list(itertools.product(*(values for _, values in self.grid))) or [()]
        draws: list[tuple[Any, ...]] = [()]
        if self.random:
            rng = random.Random(self.sample_seed)
            draws = [tuple(axis.draw(rng) for _, axis in self.random) for _ in range(self.samples)]
        names = self.axes
        return [
            Setting(i, tuple(zip(names, (*g, *d), strict=True)))
            for i, (g, d) in enumerate(itertools.product(grid, draws))
        ]

    def runs(self, settings: Sequence[Setting] | None = None) -> list[Run]:
        """Every run of the sweep, each checked and keyed (SpecError on a setting the parser refuses)."""
        out: list[Run] = []
        for setting in settings if settings is not None else self.settings():
            for learner in self.learners or (None,):
                for profile in self.profiles or (None,):
                    tables = self.resolve(setting, learner, profile)
                    params = resolved_params(tables, self.source)
                    name_l = str(getattr(params[0].learning, "algorithm", "q"))
                    name_p = params[1].profile
                    for seed in self.seeds:
                        key = run_key(params, seed, self.perception)
                        out.append(Run(key, setting, name_l, name_p, seed, tables, self.perception))
        return out

    def resolve(self, setting: Setting, learner: str | None, profile: str | None) -> dict[str, Any]:
        """The ``[dms]``/``[sim]`` tables of one setting, checked by the config parser."""
        tables = copy.deepcopy(dict(self.base))
        overrides: list[tuple[str, str, Any]] = [("sweep", p, v) for p, v in setting.values]
        if learner is not None:
            overrides.append(("sweep", "dms.learning.algorithm", learner))
        if profile is not None:
            overrides.append(("sweep", "sim.profile", profile))
        for where, path, value in overrides:
            try:
                set_path(tables, path, value)
            except SpecError as exc:
                raise SpecError(f"{self.source}: [{where}] {path!r}: {exc}") from None
        check_tables(tables, self.source, f"{setting.label}" + (f", learner {learner}" if learner else "")
                     + (f", profile {profile}" if profile else ""))  # fmt: skip
        return tables


def _fmt(v: Any) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


# -- loading ---------------------------------------------------------------------------------


def load_spec(path: str | Path) -> SweepSpec:
    """Read, check and resolve a spec file (SpecError naming the file, table and key)."""
    source = str(path)
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise SpecError(f"{source}: cannot read: {exc.strerror or exc}") from None
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise SpecError(f"{source}: not UTF-8 text ({exc.reason})") from None
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{source}: malformed TOML: {exc}") from None
    except RecursionError:
        raise SpecError(f"{source}: malformed TOML: nested too deeply") from None
    return parse_spec(data, source=source, base_dir=Path(path).parent)


def parse_spec(data: Mapping[str, Any], *, source: str = "<spec>", base_dir: Path | None = None) -> SweepSpec:
    """Check an already-parsed spec; every setting of a grid is checked here."""
    unknown = sorted(set(data) - {"sweep", *TABLES})
    if unknown:
        raise SpecError(f"{source}: unknown table {unknown[0]!r} (known: sweep, {', '.join(TABLES)})")
    sweep = data.get("sweep")
    if not isinstance(sweep, Mapping):
        raise SpecError(f"{source}: [sweep] table missing (it names the seeds and what to vary)")
    for key in sweep:
        if key not in SWEEP_KEYS:
            raise SpecError(f"{source}: [sweep] key {key!r}: unknown key (known keys: {', '.join(sorted(SWEEP_KEYS))})")

    def where(key: str) -> str:
        return f"{source}: [sweep] key {key!r}"

    base: dict[str, Any] = {}
    if "config" in sweep:
        cfg_path = sweep["config"]
        if not isinstance(cfg_path, str) or not cfg_path:
            raise SpecError(f"{where('config')}: must be a file name, got {cfg_path!r}")
        full = Path(cfg_path) if base_dir is None or Path(cfg_path).is_absolute() else base_dir / cfg_path
        try:
            cfg = load_config(full)
        except ConfigError as exc:
            raise SpecError(f"{where('config')}: {exc}") from None
        base = {k: copy.deepcopy(v) for k, v in cfg.sections.items() if k in TABLES}
    for name in TABLES:
        if name in data:
            if not isinstance(data[name], Mapping):
                raise SpecError(f"{source}: [{name}] must be a table")
            base[name] = _merge(base.get(name, {}), data[name])
    check_tables(base, source, "base")
    seeds = _seeds(sweep.get("seeds"), where("seeds"))
    learners = _names(sweep.get("learners", []), where("learners"))
    profiles = _names(sweep.get("profiles", []), where("profiles"))
    search = sweep.get("search", "grid")
    if search not in ("grid", "random"):
        raise SpecError(f"{where('search')}: must be 'grid' or 'random', got {search!r}")
    grid = _grid(sweep.get("grid", {}), f"{source}: [sweep.grid]")
    rand = _random(sweep.get("random", {}), f"{source}: [sweep.random]")
    if search == "grid" and rand:
        raise SpecError(f"{source}: [sweep.random] is set but search = 'grid' (say search = 'random')")
    if search == "random" and not rand:
        raise SpecError(f"{where('search')}: 'random' needs a [sweep.random] table of ranges")
    samples = _int(sweep.get("samples", 1 if search == "grid" else None), where("samples"), 1, MAX_RUNS)
    sample_seed = _int(sweep.get("sample_seed", 0), where("sample_seed"), 0, 2**63 - 1)
    metric = sweep.get("metric", "fig8")
    if not isinstance(metric, str) or metric not in METRICS:
        raise SpecError(f"{where('metric')}: must be one of {', '.join(METRICS)}, got {metric!r}")
    direction = sweep.get("direction", "minimize" if metric == "decisions_to_final" else "maximize")
    if direction not in ("maximize", "minimize"):
        raise SpecError(f"{where('direction')}: must be 'maximize' or 'minimize', got {direction!r}")
    perception = sweep.get("perception", "oracle")
    if perception not in ("oracle", "camera"):
        raise SpecError(f"{where('perception')}: must be 'oracle' or 'camera', got {perception!r}")
    spec = SweepSpec(source, seeds, learners, profiles, grid, rand, samples, sample_seed, metric, direction,
                     base, perception)  # fmt: skip
    n_settings = math.prod(len(v) for _, v in grid) * (samples if rand else 1)
    total = n_settings * max(len(learners), 1) * max(len(profiles), 1) * len(seeds)
    if total > MAX_RUNS:
        raise SpecError(f"{source}: [sweep] {total} runs is more than {MAX_RUNS}")
    for path, axis in rand:  # each random axis at its bounds, the others at the base
        for value in axis.bounds():
            spec.resolve(Setting(0, ((path, value),)), None, None)
    return spec


def _merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(copy.deepcopy(base))
    for k, v in over.items():
        out[k] = _merge(out[k], v) if isinstance(v, Mapping) and isinstance(out.get(k), Mapping) else copy.deepcopy(v)
    return out


def _int(value: Any, where: str, lo: int, hi: int) -> int:
    if value is None:
        raise SpecError(f"{where}: required key is missing")
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise SpecError(f"{where}: must be a whole number in [{lo}, {hi}], got {value!r}")
    return value


def _seeds(value: Any, where: str) -> tuple[int, ...]:
    if value is None:
        raise SpecError(f"{where}: required key is missing (e.g. seeds = \"0-99\")")
    seeds: list[int] = []
    if isinstance(value, str):
        for part in value.split(","):
            m = re.fullmatch(r"\s*(\d{1,18})\s*(?:-\s*(\d{1,18})\s*)?", part)
            if m is None:
                raise SpecError(f"{where}: not a seed list like \"0-99\" or \"1,4,7\": {value!r}")
            lo, hi = int(m.group(1)), int(m.group(2) or m.group(1))
            if hi < lo or hi - lo >= MAX_RUNS:
                raise SpecError(f"{where}: bad range {part.strip()!r}")
            seeds.extend(range(lo, hi + 1))
    elif isinstance(value, list):
        for s in value:
            seeds.append(_int(s, where, 0, 2**63 - 1))
    else:
        raise SpecError(f"{where}: must be a string like \"0-99\" or an array of seeds, got {value!r}")
    if not seeds:
        raise SpecError(f"{where}: no seed given")
    if len(set(seeds)) != len(seeds):
        raise SpecError(f"{where}: a seed is given twice")
    if len(seeds) > MAX_RUNS:
        raise SpecError(f"{where}: more than {MAX_RUNS} seeds")
    return tuple(seeds)


def _names(value: Any, where: str) -> tuple[str, ...]:
    if not isinstance(value, list) or not all(isinstance(v, str) and v for v in value):
        raise SpecError(f"{where}: must be an array of names, got {value!r}")
    if len(set(value)) != len(value):
        raise SpecError(f"{where}: a name is given twice")
    return tuple(value)


def _grid(table: Any, where: str) -> tuple[tuple[str, tuple[Any, ...]], ...]:
    if not isinstance(table, Mapping):
        raise SpecError(f"{where}: must be a table of path = [values]")
    axes = []
    for path, values in table.items():
        try:
            parse_path(path)
        except SpecError as exc:
            raise SpecError(f"{where} key {path!r}: {exc}") from None
        if not isinstance(values, list) or not values:
            raise SpecError(f"{where} key {path!r}: must be a non-empty array of values, got {values!r}")
        if len({json.dumps(v, sort_keys=True, default=str) for v in values}) != len(values):
            raise SpecError(f"{where} key {path!r}: a value is given twice")
        axes.append((path, tuple(values)))
    return tuple(axes)


def _random(table: Any, where: str) -> tuple[tuple[str, RandomAxis], ...]:
    if not isinstance(table, Mapping):
        raise SpecError(f"{where}: must be a table of path = {{low, high}} or {{choices}}")
    axes = []
    for path, t in table.items():
        at = f"{where} key {path!r}"
        try:
            parse_path(path)
        except SpecError as exc:
            raise SpecError(f"{at}: {exc}") from None
        if not isinstance(t, Mapping):
            raise SpecError(f"{at}: must be {{low = .., high = ..}} or {{choices = [..]}}, got {t!r}")
        extra = sorted(set(t) - {"low", "high", "log", "int", "choices"})
        if extra:
            raise SpecError(f"{at}: unknown key {extra[0]!r} (known: low, high, log, int, choices)")
        if "choices" in t:
            choices = t["choices"]
            if set(t) != {"choices"} or not isinstance(choices, list) or not choices:
                raise SpecError(f"{at}: choices is a non-empty array, alone")
            axes.append((path, RandomAxis(choices=tuple(choices))))
            continue
        low, high = t.get("low"), t.get("high")
        for name, v in (("low", low), ("high", high)):
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise SpecError(f"{at}: {name} must be a finite number, got {v!r}")
        log, integer = t.get("log", False), t.get("int", False)
        if not isinstance(log, bool) or not isinstance(integer, bool):
            raise SpecError(f"{at}: log and int are true or false")
        assert isinstance(low, int | float) and isinstance(high, int | float)
        if not low < high:
            raise SpecError(f"{at}: low must be below high, got {low} and {high}")
        if log and low <= 0:
            raise SpecError(f"{at}: log needs low > 0, got {low}")
        if integer and not (float(low).is_integer() and float(high).is_integer()):
            raise SpecError(f"{at}: int needs whole bounds, got {low} and {high}")
        axes.append((path, RandomAxis(float(low), float(high), log, integer)))
    return tuple(axes)

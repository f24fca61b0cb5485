"""Properties of the sweep spec's parser (:mod:`dms.simulation.sweep_spec`): it refuses exactly
what the config parser refuses, in one line naming the key, and never fails any other way."""

from __future__ import annotations

import math
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

from dms.simulation.sweep_spec import SpecError, parse_spec
from dms.simulation.sweep_tables import parse_path, resolved_params, run_key, set_path

FLOATS = st.floats(allow_nan=True, allow_infinity=True, width=64)


@given(st.lists(FLOATS, min_size=1, max_size=4, unique_by=repr))
def test_a_grid_axis_is_accepted_exactly_when_every_value_is_in_its_range(values: list[float]) -> None:
    data = {"sweep": {"seeds": [0], "grid": {"dms.learning.gamma": values}}}
    ok = all(math.isfinite(v) and 0 <= v <= 1 for v in values)
    try:
        spec = parse_spec(data, source="s.toml")
        runs = spec.runs()
    except SpecError as exc:
        assert not ok
        text = str(exc)
        assert "\n" not in text and text.startswith("s.toml") and "'learning.gamma'" in text, text
    else:
        assert ok
        assert [dict(r.setting.values)["dms.learning.gamma"] for r in runs] == values
        assert [r.tables["dms"]["learning"]["gamma"] for r in runs] == values


@given(st.integers(0, 10**6), st.integers(0, 300))
def test_a_seed_range_is_every_seed_from_its_first_to_its_last(lo: int, span: int) -> None:
    spec = parse_spec({"sweep": {"seeds": f"{lo}-{lo + span}"}})
    assert spec.seeds == tuple(range(lo, lo + span + 1))
    assert len({r.key for r in spec.runs()}) == span + 1  # a run per seed, each its own key


TOML_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(-(2**70), 2**70) | FLOATS | st.text(max_size=12),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=12), inner, max_size=3),
    max_leaves=12,
)
KEYS = st.sampled_from(["seeds", "learners", "profiles", "search", "samples", "sample_seed", "metric", "direction",
                        "grid", "random", "perception", "config", "other"])  # fmt: skip
PATHS = st.sampled_from(["dms.learning.gamma", "dms.tick_s", "dms.phases[0].alpha", "dms.phases[9].alpha",
                         "sim.profiles.never_plays.play_p", "sim.room_distance_m", "dms", "x.y", "dms.learning[0]",
                         "dms.drives[1].maximum", "sim.profile"])  # fmt: skip


@pytest.mark.slow  # many seconds of wall time: `-m slow`, run by .ci/run
@given(st.dictionaries(KEYS, TOML_VALUES, max_size=5),
       st.dictionaries(PATHS, TOML_VALUES, max_size=3), st.dictionaries(PATHS, TOML_VALUES, max_size=2))  # fmt: skip
def test_any_spec_is_accepted_or_refused_in_one_line(sweep: dict[str, Any], grid: dict[str, Any],
                                                     rand: dict[str, Any]) -> None:  # fmt: skip
    sweep = {"seeds": "0-1", **sweep}
    if grid:
        sweep["grid"] = grid
    if rand:
        sweep.update(random=rand, search="random", samples=2)
    sweep.pop("config", None)  # a file name: the config loader's own tests cover it
    try:
        spec = parse_spec({"sweep": sweep}, source="s.toml")
        runs = spec.runs()
    except SpecError as exc:
        assert "\n" not in str(exc) and str(exc).startswith("s.toml"), str(exc)
    else:
        assert len(runs) == len(spec.settings()) * max(len(spec.learners), 1) * max(len(spec.profiles), 1) * len(
            spec.seeds
        )


@given(st.lists(st.sampled_from(["dms", "sim"]), min_size=1, max_size=1),
       st.lists(st.from_regex(r"[a-z_][a-z0-9_]{0,8}", fullmatch=True), min_size=1, max_size=3),
       st.lists(st.integers(0, 99), max_size=2))  # fmt: skip
def test_a_dotted_path_parses_back_to_its_parts(table: list[str], names: list[str], index: list[int]) -> None:
    path = ".".join([*table, *names]) + "".join(f"[{i}]" for i in index)
    assert parse_path(path) == [*table, *names, *index]


@pytest.mark.slow  # many seconds of wall time: `-m slow`, run by .ci/run
@given(st.dictionaries(st.sampled_from(["gamma", "initial_q", "no_dominant_value"]),
                       st.floats(0, 1), min_size=1, max_size=3), st.integers(0, 2**40))  # fmt: skip
def test_a_run_key_is_the_parameters_not_how_they_are_written(values: dict[str, float], seed: int) -> None:
    a: dict[str, Any] = {}
    b: dict[str, Any] = {}
    for k, v in values.items():
        set_path(a, f"dms.learning.{k}", v)
    for k, v in reversed(list(values.items())):
        set_path(b, f"dms.learning.{k}", v)
    pa, pb = resolved_params(a, "a"), resolved_params(b, "b")
    assert run_key(pa, seed, "oracle") == run_key(pb, seed, "oracle")
    assert run_key(pa, seed, "oracle") != run_key(pa, seed + 1, "oracle")
    assert run_key(pa, seed, "oracle") != run_key(pa, seed, "camera")
    default = resolved_params({}, "c")
    same = all(v == {"gamma": 0.8, "initial_q": 0.0, "no_dominant_value": 0.0}[k] for k, v in values.items())
    assert (run_key(pa, seed, "oracle") == run_key(default, seed, "oracle")) == same


def test_a_path_into_an_array_or_a_profile_keeps_the_rest_of_its_defaults() -> None:
    tables: dict[str, Any] = {}
    set_path(tables, "dms.phases[2].alpha", 0.3)
    set_path(tables, "sim.profiles.never_plays.correct_p", 0.5)
    spec = parse_spec({"sweep": {"seeds": [0]}, **tables})
    phases = spec.base["dms"]["phases"]
    assert [p["duration_min"] for p in phases] == [180.0, 90.0, 60.0, 40.0] and phases[2]["alpha"] == 0.3
    assert spec.base["sim"]["profiles"]["never_plays"]["play_p"] == 0.0  # the built-in profile's, kept

"""A new behaviour is one file: registered in a module of its own, it appears in the learning,
the config, the trace, the report and the Gymnasium action space with no other edit."""

from __future__ import annotations

import csv
import importlib
import io
import sys
import textwrap
from collections.abc import Iterator
from pathlib import Path

import pytest

from dms.behaviours import action_names, behaviour_spec, unregister_behaviour
from dms.params import DmsParams
from tests.plugin_dist import behaviour_module

DANCE_MODULE = behaviour_module("waltz", "Waltz")
"""docs/extending.md's dance, under a name no installed plugin takes."""


@pytest.fixture
def dance(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[str]:
    """Import a tmp plugin module that registers ``waltz``; unregister it afterwards."""
    (tmp_path / "mini_waltz_plugin.py").write_text(textwrap.dedent(DANCE_MODULE), encoding="utf-8")
    monkeypatch.syspath_prepend(str(tmp_path))
    importlib.import_module("mini_waltz_plugin")
    try:
        yield "waltz"
    finally:
        unregister_behaviour("waltz")
        sys.modules.pop("mini_waltz_plugin", None)


def test_a_registered_behaviour_is_everywhere(dance: str, tmp_path: Path) -> None:
    from dms.simulation.env import MiniDmsEnv
    from dms.simulation.report import report_markdown
    from dms.simulation.sim import Simulation
    from mini_hw.config import load_config

    others = [a for a in action_names() if a not in ("play_game", "attract_attention", "sleep", "waltz")]
    assert action_names() == ("play_game", "attract_attention", "sleep", *others, "waltz")  # the paper's first
    params = DmsParams()
    assert params.actions[-1] == "waltz" and behaviour_spec("waltz").label == "Waltz"
    assert all("waltz" in allowed for allowed in params.learning.allowed.values())
    assert params.satiated_by(0) - set(others) == {"play_game", "waltz"}  # interaction (others: installed plugins)

    # Its config table: [dms.behaviours.waltz]
    config = tmp_path / "robot.toml"
    config.write_text("[dms.behaviours.waltz]\nduration_s = 15\n", encoding="utf-8")
    assert load_config(config).section("dms", DmsParams).behaviours.waltz.duration_s == 15.0

    # The learning, the trace and the report of the paper's experiment.
    trace = io.StringIO()
    simulation = Simulation(params, seed=3, trace=trace)
    try:
        result = simulation.run(duration_s=40 * 60.0)
    finally:
        simulation.close()
    visits = {(m, p): n for m, p, a, _, n in result.table.items() if a == "waltz"}
    assert len(visits) == 2 * 5 and sum(visits.values()) > 0
    actions = {row["action"] for row in csv.DictReader(io.StringIO(trace.getvalue()))}
    assert "waltz" in actions
    report = report_markdown(result, plot_name=None)
    assert "| waltz |" in report and "Waltz " in report  # its Q rows and its label in the counts

    # The Gymnasium action space.
    env = MiniDmsEnv(params, episode_s=300.0)
    assert env.action_space.n == 4 + len(others) and env.actions[-1] == "waltz"
    _, info = env.reset(seed=0)
    assert info["action_mask"][-1] is True
    env.close()


def test_registry_rejects_bad_registrations(dance: str) -> None:
    from dms.behaviours import BehaviourSpec, NoParams, register_behaviour

    spec = behaviour_spec("waltz")
    register_behaviour(spec)  # the same registration twice is harmless (a module imported again)
    with pytest.raises(ValueError, match="already registered"):
        register_behaviour(BehaviourSpec("waltz", spec.behaviour, NoParams))
    with pytest.raises(ValueError, match="identifier other than 'none'"):
        BehaviourSpec("none", spec.behaviour)
    with pytest.raises(ValueError, match="allowed must name positions"):
        BehaviourSpec("twirl", spec.behaviour, allowed=("kitchen",))
    with pytest.raises(ValueError, match="params must be a dataclass"):
        BehaviourSpec("twirl", spec.behaviour, params=dict)


def test_unregistered_is_gone_and_the_config_names_the_known_ones(tmp_path: Path) -> None:
    from mini_hw.config import ConfigError, load_config

    assert "waltz" not in DmsParams().actions
    config = tmp_path / "robot.toml"
    config.write_text("[dms.behaviours.waltz]\nduration_s = 15\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"behaviours\.waltz.*unknown behaviour \(known: play_game, attract"):
        load_config(config).section("dms", DmsParams)
    config.write_text("[dms.behaviours]\nsleep = 3\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"behaviours\.sleep.*expected a table"):
        load_config(config).section("dms", DmsParams)


TWIRL_MODULE = """
from dms.behaviours import Behaviour, BehaviourSpec, Status, register_behaviour


class Twirl(Behaviour):
    action = "twirl"

    def __init__(self, params, rng):
        super().__init__()

    def _start(self, ctx):
        return None

    def _tick(self, ctx):
        return Status.DONE


register_behaviour(BehaviourSpec("twirl", Twirl, allowed=("near",)))
"""


def test_a_module_in_the_package_registers_itself(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A file dropped into ``dms/behaviours/`` is loaded with the package (here a folder added to
    the package's path, so the test writes nothing into the source tree)."""
    import dms.behaviours as package

    (tmp_path / "twirl.py").write_text(TWIRL_MODULE, encoding="utf-8")
    monkeypatch.setattr(package, "__path__", [*package.__path__, str(tmp_path)])
    try:
        package._load_package_modules()
        assert action_names()[-1] == "twirl" and behaviour_spec("twirl").label == "Twirl"
        assert DmsParams().learning.allowed["far"][:2] == ("attract_attention", "sleep")
        assert "twirl" not in DmsParams().learning.allowed["far"]
        assert DmsParams().learning.allowed["near"][-1] == "twirl"
    finally:
        unregister_behaviour("twirl")
        sys.modules.pop("dms.behaviours.twirl", None)


def test_entry_point_plugins_load_and_a_broken_one_is_named(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from importlib.metadata import EntryPoint

    import dms.behaviours as package
    from mini_hw import registry

    (tmp_path / "mini_twirl_plugin.py").write_text(TWIRL_MODULE, encoding="utf-8")
    (tmp_path / "mini_broken_plugin.py").write_text("raise RuntimeError('oops')\n", encoding="utf-8")
    monkeypatch.syspath_prepend(str(tmp_path))
    good = EntryPoint(name="twirl", value="mini_twirl_plugin", group=package.ENTRY_POINT_GROUP)
    bad = EntryPoint(name="broken", value="mini_broken_plugin", group=package.ENTRY_POINT_GROUP)
    try:
        monkeypatch.setattr(registry, "installed_entry_points", lambda group: (good,))
        package._load_entry_points()
        assert "twirl" in action_names()
        monkeypatch.setattr(registry, "installed_entry_points", lambda group: (bad,))
        with pytest.raises(package.BehaviourPluginError, match=r"plugin 'broken' \(mini_broken_plugin\).*oops"):
            package._load_entry_points()
    finally:
        unregister_behaviour("twirl")
        for name in ("mini_twirl_plugin", "mini_broken_plugin"):
            sys.modules.pop(name, None)

"""``mini sim sweep``: a small sweep on the local pool, on a local Ray, as an Optuna study (the
three give the same rows for the same seeds), resumed after an interruption, and refused specs."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from mini_hw.cli import main

pytest.importorskip("pyarrow", reason="pip install 'mini-hw[sweep]' (pyarrow) for mini sim sweep")
pytest.importorskip("scipy", reason="pip install 'mini-hw[sweep]' (scipy) for mini sim sweep")

from dms.simulation.sweep_run import TIMING_COLUMNS  # noqa: E402
from dms.simulation.sweep_store import read_table  # noqa: E402

# Two short sessions (10 + 5 simulated minutes) instead of the paper's 370: a run in ~0.1 s of CPU.
SHORT = """
[[dms.phases]]
name = "exploration_1"
duration_min = 10
alpha = 0.8
temperature = 100
[[dms.phases]]
name = "exploitation"
duration_min = 5
alpha = 0.0
temperature = 0.1
"""
SPEC = """
[sweep]
seeds = "3-4"
[sweep.grid]
"dms.learning.gamma" = [0.0, 0.8]
"sim.profiles.student.answer_call_p" = [0.5]
""" + SHORT


def _spec(tmp: Path, text: str = SPEC, name: str = "small.toml") -> str:
    path = tmp / name
    path.write_text(text, encoding="utf-8")
    return str(path)


def _results(rows: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """What each run gave, by key, without how long it took or where."""
    return {r["key"]: {k: v for k, v in r.items() if k not in TIMING_COLUMNS and k not in ("setting", "label")}
            for r in rows}  # fmt: skip


@pytest.fixture(scope="module")
def local_sweep(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[dict[str, Any]]]:
    tmp = tmp_path_factory.mktemp("sweep")
    out = tmp / "local"
    assert main(["sim", "sweep", _spec(tmp), "--out", str(out), "--jobs", "2", "--quiet"]) == 0
    return tmp, read_table(out / "results.parquet")


def test_a_small_sweep_on_the_local_pool(local_sweep: tuple[Path, list[dict[str, Any]]], tmp_path: Path) -> None:
    tmp, rows = local_sweep
    out = tmp / "local"
    assert [(r["dms.learning.gamma"], r["seed"]) for r in rows] == [(0.0, 3), (0.0, 4), (0.8, 3), (0.8, 4)]
    assert len({r["key"] for r in rows}) == 4 and all(r["learner"] == "q" and r["profile"] == "student" for r in rows)
    for name in ("report.md", "summary.json", "match_rate.png", "wellbeing.png"):
        assert (out / name).stat().st_size > 0
    summary = json.loads((out / "summary.json").read_text())
    assert [g["n"] for g in summary["groups"]] == [2, 2]
    assert rows[0]["cell.social.near"] != "" and rows[0]["exploration_mean"] > 0
    # a run is exactly `mini sim paper` with the same [dms]/[sim] tables and seed
    config = tmp_path / "mini.toml"
    config.write_text("[dms.learning]\ngamma = 0.8\n[sim.profiles.student]\nanswer_call_p = 0.5\n" + SHORT)
    paper = tmp_path / "paper"
    assert main(["sim", "paper", "--config", str(config), "--seed", "4", "--out", str(paper), "--no-plot",
                 "--quiet"]) == 0  # fmt: skip
    s = json.loads((paper / "summary.json").read_text())
    row = rows[3]
    assert row["exploration_mean"] == pytest.approx(s["exploration"]["wellbeing_mean"], abs=1e-4)
    assert row["exploitation_mean"] == pytest.approx(s["exploitation"]["wellbeing_mean"], abs=1e-4)
    assert row["decisions"] == s["decisions"] and row["fig8"] == s["matches_paper_policy"]
    assert row["decisions_to_final"] == s["learning"]["decisions_to_final_policy"]
    assert {c: row[f"cell.{c}"] for c in ("social.near", "relax.far")} == {
        "social.near": s["policy"]["social"]["near"], "relax.far": s["policy"]["relax"]["far"]}  # fmt: skip


@pytest.mark.slow  # many seconds of wall time: `-m slow`, run by .ci/run
def test_the_same_spec_on_a_local_ray_gives_the_same_rows(local_sweep: tuple[Path, list[dict[str, Any]]]) -> None:
    pytest.importorskip("ray", reason="pip install 'mini-hw[ray]' for mini sim sweep --ray")
    tmp, rows = local_sweep
    out = tmp / "ray"
    assert main(["sim", "sweep", str(tmp / "small.toml"), "--out", str(out), "--ray", "local", "--jobs", "2",
                 "--quiet", "--no-plot"]) == 0  # fmt: skip
    ray_rows = read_table(out / "results.parquet")
    assert _results(ray_rows) == _results(rows)
    assert [r["key"] for r in ray_rows] == [r["key"] for r in rows]


@pytest.mark.slow  # many seconds of wall time: `-m slow`, run by .ci/run
def test_the_same_spec_as_an_optuna_study_gives_the_same_rows(
    local_sweep: tuple[Path, list[dict[str, Any]]], capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("optuna", reason="pip install 'mini-hw[study]' for mini sim sweep --study")
    tmp, rows = local_sweep
    out, storage = tmp / "study", tmp / "study.log"
    args = ["sim", "sweep", str(tmp / "small.toml"), "--out", str(out), "--study", str(storage), "--jobs", "1",
            "--quiet", "--no-plot"]  # fmt: skip
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "maximize fig8 over 2 trials" in text and "best: trial" in text
    assert _results(read_table(out / "results.parquet")) == _results(rows)
    import optuna

    study = optuna.load_study(study_name="small", storage=optuna.storages.JournalStorage(
        optuna.storages.journal.JournalFileBackend(str(storage))))  # fmt: skip
    assert sorted(t.params["dms.learning.gamma"] for t in study.trials) == [0.0, 0.8]
    by_gamma = {g: [r["fig8"] for r in rows if r["dms.learning.gamma"] == g] for g in (0.0, 0.8)}
    for t in study.trials:
        assert t.value == pytest.approx(sum(by_gamma[t.params["dms.learning.gamma"]]) / 2)
    assert main(args) == 0  # the study is complete: nothing is run again
    assert "ran " not in capsys.readouterr().out


def test_the_learner_axis_runs_each_learner_on_the_same_seeds(tmp_path: Path) -> None:
    spec = _spec(tmp_path, '[sweep]\nseeds = "3-4"\nlearners = ["q", "dyna-q+"]\n' + SHORT)
    out = tmp_path / "out"
    assert main(["sim", "sweep", spec, "--out", str(out), "--jobs", "1", "--quiet", "--no-plot"]) == 0
    rows = read_table(out / "results.parquet")
    assert [(r["learner"], r["seed"]) for r in rows] == [("q", 3), ("q", 4), ("dyna-q+", 3), ("dyna-q+", 4)]
    assert [r["planning_updates"] > 0 for r in rows] == [False, False, True, True]
    report = (out / "report.md").read_text()
    assert "Paired on the same seeds (2, setting 0, profile student): dyna-q+ minus q decisions" in report


def test_a_resumed_sweep_redoes_nothing_and_gives_the_same_table(
    local_sweep: tuple[Path, list[dict[str, Any]]], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    tmp, rows = local_sweep
    out = tmp_path / "resume"
    spec = str(tmp / "small.toml")
    assert main(["sim", "sweep", spec, "--out", str(out), "--jobs", "1", "--max-runs", "3", "--quiet"]) == 0
    assert "3 of 4 runs in" in capsys.readouterr().out and not (out / "report.md").exists()
    with (out / "runs.jsonl").open("ab") as f:
        f.write(b'{"key": "a line cut by a kill')  # a torn last line: skipped, never fatal
    assert main(["sim", "sweep", spec, "--out", str(out), "--jobs", "1", "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "3 already done, 1 to run" in text and "ran 1 runs" in text
    resumed = read_table(out / "results.parquet")
    assert _strip(resumed) == _strip(rows)
    keys = [json.loads(line)["key"] for line in (out / "runs.jsonl").read_bytes().splitlines() if line.endswith(b"}")]
    assert len(keys) == len(set(keys)) == 4


def _strip(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]


@pytest.mark.slow  # many seconds of wall time: `-m slow`, run by .ci/run
def test_an_interrupted_sweep_keeps_its_finished_runs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = _spec(tmp_path, SPEC.replace('seeds = "3-4"', 'seeds = "0-9"'))
    out = tmp_path / "out"
    # Ctrl-C as at a terminal: a suite started in the background by a non-interactive shell (`.ci/run &`)
    # has SIGINT ignored, every child inherits that, and Python then keeps it ignored (the sweep ran
    # to its end and exited 0). The shipped entry point, with SIGINT's default handler put back.
    terminal = ("import signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
                "from mini_hw.cli import main; sys.exit(main())")  # fmt: skip
    proc = subprocess.Popen([sys.executable, "-c", terminal, "sim", "sweep", spec, "--out", str(out), "--jobs", "1",
                             "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    journal = out / "runs.jsonl"
    deadline = time.monotonic() + 300
    while not (journal.exists() and journal.read_bytes().count(b"\n") >= 2):
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and "run the same command to resume" in err, err
    done = journal.read_bytes().count(b"\n")
    assert 2 <= done < 20
    assert main(["sim", "sweep", spec, "--out", str(out), "--jobs", "1", "--quiet", "--no-plot"]) == 0
    assert f"{done} already done, {20 - done} to run" in capsys.readouterr().out
    assert journal.read_bytes().count(b"\n") == 20 and len(read_table(out / "results.parquet")) == 20


@pytest.mark.parametrize(
    ("body", "expected"),
    [
        ('[sweep]\nseeds = "0-1"\n[sweep.grid]\n"dms.learning.gamma" = [0.5, 1.5]\n',
         "'learning.gamma': must be in [0, 1]"),
        ('[sweep]\nseeds = "0-1"\n[sweep.grid]\n"dms.learning.gama" = [0.5]\n', "'learning.gama': unknown key"),
        ('[sweep]\nseeds = "0-1"\nlearners = ["q", "nope"]\n', "learning.algorithm"),
        ('[sweep]\nseeds = "0-1"\nprofiles = ["nobody"]\n', "'profile': 'nobody' is not defined"),
        ('[sweep]\nseeds = "x"\n', "[sweep] key 'seeds'"),
        ('[sweep]\nseeds = "0-1"\nsearch = "random"\nsamples = 3\n[sweep.random]\n'
         '"dms.tick_s" = {low = 0.5, high = 9999}\n',
         "'tick_s': must be in (0, 3600]"),
        ('[sweep]\nseeds = "0-1"\nsurch = "grid"\n', "[sweep] key 'surch': unknown key"),
        ('[sweep]\nseeds = "0-1"\n[dms]\ntick_s = -1\n', "'tick_s'"),
    ],
)  # fmt: skip
def test_a_bad_spec_is_refused_in_one_line_naming_the_key(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], body: str, expected: str
) -> None:
    spec = _spec(tmp_path, body, "bad.toml")
    assert main(["sim", "sweep", spec, "--out", str(tmp_path / "out"), "--jobs", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert expected in err and "bad.toml" in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "out" / "runs.jsonl").exists() or not (tmp_path / "out" / "runs.jsonl").read_bytes()


@pytest.mark.slow  # starts a Ray cluster: `-m slow`, run by .ci/run
def test_the_local_ray_lets_no_client_in_without_its_token(tmp_path: Path) -> None:
    """``--ray local``'s cluster listens on every interface (Ray's choice); a client without the
    cluster's token (another home, no ``~/.ray/auth_token``) is refused."""
    import os
    import subprocess
    import sys

    pytest.importorskip("ray", reason="pip install 'mini-hw[ray]' for mini sim sweep --ray")
    from dms.simulation.sweep_run import RayCluster

    cluster = RayCluster("local", 1)
    try:
        import ray

        address = ray.get_runtime_context().gcs_address
        stranger = {"PATH": os.environ["PATH"], "HOME": str(tmp_path), "RAY_AUTH_MODE": "disabled"}
        code = ("import ray, sys\ntry:\n    ray.init(address=sys.argv[1], log_to_driver=False)\n    print('IN')\n"
                "except Exception as exc:\n    print('refused', type(exc).__name__)\n")  # fmt: skip
        out = subprocess.run([sys.executable, "-c", code, address], capture_output=True, text=True, env=stranger,
                             cwd=tmp_path, timeout=180, check=False).stdout  # fmt: skip
    finally:
        cluster.close()
    assert "refused AuthenticationError" in out and "IN" not in out.split(), out

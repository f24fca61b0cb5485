"""``mini serve`` in its own process: ``mini devices`` and ``mini dms run`` on its client config,
``mini fleet``, and an independent Zenoh client seeing the robot."""

from __future__ import annotations

import json
import os
import signal
import stat
import subprocess
import sys
import threading
import tomllib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest
import zenoh

from mini_hw.cli import main
from mini_hw.zenoh_session.secret import load_or_create_secret_file, read_secret_file
from mini_hw.zenoh_session.session import zenoh_config
from tests.drivers.zenoh.served import ROOT, eventually, free_port, raw_client, wait_for_robot


@dataclass
class Serve:
    robot: str
    endpoint: str
    client_config: Path
    process: subprocess.Popen[str]
    session: zenoh.Session
    secret_file: Path


@pytest.fixture(scope="module")
def serve(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Serve]:
    tmp = tmp_path_factory.mktemp("serve")
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    client_config = tmp / "remote.toml"
    cmd = [sys.executable, "-m", "mini_hw.cli", "serve", "--robot", "lab-1", "--listen", endpoint,
           "--client-config", str(client_config), "--camera-fps", "10"]
    process = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    session = None
    try:
        # no --secret-file: a random secret, which only the client config (mode 0600) carries
        assert eventually(client_config.exists, 30.0), "mini serve wrote no client config"
        secret = tomllib.loads(client_config.read_text())["leds"]["secret"]
        secret_file = tmp / "fleet.secret"  # for `mini fleet --secret-file`
        secret_file.write_text(secret)
        secret_file.chmod(0o600)
        session = zenoh.open(zenoh_config(connect=[endpoint], secret=secret))
        assert wait_for_robot(session, "lab-1", 30.0), "mini serve did not come up"
        yield Serve("lab-1", endpoint, client_config, process, session, secret_file)
    finally:
        process.terminate()
        try:
            process.wait(20)
        except subprocess.TimeoutExpired:
            process.kill()
        if session is not None:
            session.close()




def test_mini_devices_reaches_all_eight_devices(serve: Serve, capsys: pytest.CaptureFixture[str]) -> None:
    assert 'driver = "zenoh"' in serve.client_config.read_text()
    assert stat.S_IMODE(serve.client_config.stat().st_mode) == 0o600
    assert main(["devices", "--config", str(serve.client_config)]) == 0
    lines = [line for line in capsys.readouterr().out.splitlines() if " zenoh " in line]
    assert len(lines) == 8 and all(line.endswith(" ok") for line in lines), lines


def test_an_independent_zenoh_client_sees_the_token_and_the_publications(serve: Serve) -> None:
    tokens = [str(r.ok.key_expr) for r in serve.session.liveliness().get("mini/**", timeout=5.0) if r.ok]
    assert "mini/lab-1" in tokens
    seen: dict[str, bytes] = {}
    priorities: dict[str, set[str]] = {}
    got = threading.Event()

    def on_sample(sample: zenoh.Sample) -> None:
        seen[str(sample.key_expr)] = sample.payload.to_bytes()
        priorities.setdefault(str(sample.key_expr), set()).add(str(sample.priority))  # zenoh.Priority: unhashable
        if "mini/lab-1/camera/frame" in seen and "mini/lab-1/servos/state" in seen and len(seen) > 8:
            got.set()

    sub = serve.session.declare_subscriber("mini/lab-1/**", on_sample)
    try:
        assert got.wait(15.0), sorted(seen)
    finally:
        sub.undeclare()
    assert json.loads(seen["mini/lab-1/touch/health"])["ok"] is True
    assert set(json.loads(seen["mini/lab-1/servos/state"])["positions"]) >= {"base", "head_pan"}
    assert seen["mini/lab-1/camera/frame"][:4] == b"MRGB"
    # Frames in Zenoh's low-priority queue, everything else in the default one: a link backed up by
    # frames never drops an event queued behind them (docs/remote.md).
    assert priorities.pop("mini/lab-1/camera/frame") == {str(zenoh.Priority.DATA_LOW)}
    assert priorities == dict.fromkeys(priorities, {str(zenoh.Priority.DATA)}), priorities


def test_mini_fleet_lists_the_robot_with_health_and_dms_state(serve: Serve, capsys: pytest.CaptureFixture[str]) -> None:
    serve.session.put("mini/lab-1/dms/state", json.dumps({"phase": "exploration_1", "action": "play"}))

    def fleet_output() -> str:
        assert main(["fleet", "--connect", serve.endpoint, "--timeout", "3", "--secret-file",
                     str(serve.secret_file)]) == 0
        return capsys.readouterr().out

    out = fleet_output()
    tick = threading.Event()
    for _ in range(100):  # the DMS state is a publication: wait (bounded) until the robot has it
        if "phase exploration_1" in out:
            break
        tick.wait(0.05)
        out = fleet_output()
    assert "lab-1: 8/8 devices healthy, dms phase exploration_1, dominant none, action play" in out
    assert "servos   FakeServos" in out
    assert "  watchdog: " in out and "made safe" in out


def test_mini_dms_run_on_the_client_config_lands_on_the_served_robot(serve: Serve, tmp_path: Path) -> None:
    client = raw_client(serve.session, "lab-1")  # the robot takes commands only from a live client

    def call(device: str, method: str, args: dict[str, object]) -> object:
        for reply in serve.session.get(f"mini/lab-1/{device}/call/{method}", payload=json.dumps(args), timeout=5.0,
                                       attachment=client):  # fmt: skip
            assert reply.ok is not None, reply.err and reply.err.payload.to_bytes()
            return json.loads(reply.ok.payload.to_bytes())["result"]
        raise AssertionError("no reply")

    telemetry: dict[str, list[bytes]] = {}

    def on_sample(sample: zenoh.Sample) -> None:
        telemetry.setdefault(str(sample.key_expr), []).append(sample.payload.to_bytes())

    sub = serve.session.declare_subscriber("mini/lab-1/**", on_sample)
    call("servos", "move", {"targets": {"base": 30.0}})
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    run = subprocess.run(
        [sys.executable, "-m", "mini_hw.cli", "dms", "run", "--config", str(serve.client_config), "--duration", "3",
         "--db", str(tmp_path / "dms.sqlite"), "--seed", "1"],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=120,
    )
    sub.undeclare()
    assert run.returncode == 0, run.stderr[-2000:]
    assert "in all; saved to" in run.stdout
    # Connecting is not recovering: no device "recovered" at start with no fault, servos enabled once.
    assert "recovered" not in run.stderr and run.stderr.count("servos: torque on") == 1, run.stderr[-3000:]
    # The served robot forwards its devices' telemetry; the DMS process forwards the DMS's.
    moved = [json.loads(p) for p in telemetry.get("mini/lab-1/telemetry/servos/state", [])]
    assert any(m["message"].get("goal_deg", {}).get("base") == 30.0 for m in moved), moved[:3]
    # ...and the robot keeps the DMS process's last state for `status` (what `mini fleet` shows).
    status = [json.loads(r.ok.payload.to_bytes()) for r in serve.session.get("mini/lab-1/status", timeout=5.0) if r.ok]
    dms = status[0]["result"]["dms"]
    assert dms is not None and {"drives", "action", "wellbeing_pct"} <= set(dms), (dms, run.stderr[-2000:])
    # The DMS's robot closed through the zenoh driver: the served robot went to its rest pose.
    assert call("servos", "positions", {})["base"] != 30.0  # type: ignore[index]


def test_serve_refuses_a_network_endpoint_without_tls(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["serve", "--robot", "r", "--listen", "tcp/0.0.0.0:7447"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "in clear" in err[0] and "tls/HOST:PORT" in err[0] and "--insecure" in err[0]


def test_a_zenoh_config_without_tls_does_not_make_plain_tcp_acceptable(tmp_path: Path) -> None:
    """Issue 18: the guard only checked that --zenoh-config existed: ``{}`` served plain TCP on
    0.0.0.0 with the secret in clear. (A subprocess: on the old guard it serves until killed.)"""
    empty = tmp_path / "empty.json5"
    empty.write_text("{}\n")
    cmd = [sys.executable, "-m", "mini_hw.cli", "serve", "--robot", "r", "--listen", f"tcp/0.0.0.0:{free_port()}",
           "--zenoh-config", str(empty)]  # fmt: skip
    try:
        done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=30)
    except subprocess.TimeoutExpired:
        pytest.fail("mini serve listened on 0.0.0.0 in clear")
    assert done.returncode == 2 and done.stderr.count("\n") == 1 and "in clear" in done.stderr


@pytest.mark.parametrize(
    ("endpoint", "config", "insecure", "refused"),
    [
        ("tcp/127.0.0.1:7447", None, False, None),
        ("tcp/[::1]:7447", None, False, None),
        ("tcp/192.168.1.5:7447", "cfg.json5", False, "in clear"),
        ("udp/0.0.0.0:7447", "cfg.json5", False, "in clear"),
        ("tls/0.0.0.0:7447", None, False, "needs a --zenoh-config"),
        ("tls/0.0.0.0:7447", "cfg.json5", False, None),
        ("quic/0.0.0.0:7447", "cfg.json5", False, None),
        ("tcp/0.0.0.0:7447", None, True, None),
    ],
)
def test_off_loopback_needs_tls_or_an_explicit_insecure(
    endpoint: str, config: str | None, insecure: bool, refused: str | None
) -> None:
    from mini_hw.zenoh_session.endpoints import listen_problem

    problem = listen_problem(endpoint, config, insecure)
    assert (problem is None) if refused is None else (problem is not None and refused in problem)


def test_serve_refuses_a_bad_robot_name(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["serve", "--robot", "a/*", "--listen", "tcp/127.0.0.1:1"]) == 2
    assert "robot name" in capsys.readouterr().err


def test_fleet_with_no_robot_says_so(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["fleet", "--connect", f"tcp/127.0.0.1:{free_port()}", "--timeout", "0.5"]) == 1
    assert "no robot seen" in capsys.readouterr().out


def test_fleet_without_the_secret_sees_no_robot(serve: Serve, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["fleet", "--connect", serve.endpoint, "--timeout", "1"]) == 1
    assert "no --secret-file given" in capsys.readouterr().out


def test_sigterm_stops_serve_cleanly_and_its_secret_file_is_made_private(tmp_path: Path) -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    secret_file = tmp_path / "robot.secret"
    client_config = tmp_path / "remote.toml"
    cmd = [sys.executable, "-m", "mini_hw.cli", "serve", "--robot", "stopme", "--listen", endpoint,
           "--secret-file", str(secret_file), "--client-config", str(client_config)]
    process = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert eventually(client_config.exists, 30.0), process.stderr
    assert stat.S_IMODE(secret_file.stat().st_mode) == 0o600
    assert f'secret_file = "{secret_file.resolve()}"' in client_config.read_text()
    assert "secret =" not in client_config.read_text()
    with zenoh.open(zenoh_config(connect=[endpoint], secret=read_secret_file(secret_file))) as session:
        assert wait_for_robot(session, "stopme", 30.0)
        process.send_signal(signal.SIGTERM)
        out, err = process.communicate(timeout=30)
        assert process.returncode == 0, err
        assert "robot 'stopme' on" in out
        assert wait_for_robot(session, "stopme", 15.0, present=False)


def test_serve_on_a_port_in_use_is_one_line_and_exit_1(serve: Serve, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["serve", "--robot", "second", "--listen", serve.endpoint]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot open a Zenoh session" in err[0], err


def test_serve_refuses_a_secret_file_others_can_read(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    secret_file = tmp_path / "robot.secret"
    load_or_create_secret_file(secret_file)
    secret_file.chmod(0o644)
    assert main(["serve", "--robot", "r", "--listen", f"tcp/127.0.0.1:{free_port()}",
                 "--secret-file", str(secret_file)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "readable by others (mode 0644)" in err[0], err


def test_serve_refuses_a_malformed_secret_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    secret_file = tmp_path / "robot.secret"
    secret_file.write_text("short\n")
    secret_file.chmod(0o600)
    assert main(["serve", "--robot", "r", "--listen", f"tcp/127.0.0.1:{free_port()}",
                 "--secret-file", str(secret_file)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "16-256 characters" in err[0], err
@pytest.mark.slow  # seconds of wall time in processes of its own: `-m slow`, run by .ci/run


def test_mini_fleet_counts_a_dms_process_as_one_client_program(
    serve: Serve, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """One ``mini dms run`` on the client config opens a link per device (8): ``mini fleet`` says
    one client program with 8 device links, and the DMS state in words, no raw clock reading
    (issue 19: "8 clients (4 driving)" and ``t_s=12068.69263855``)."""
    import re

    from tests.service.procs import MiniRun

    def watchdog() -> tuple[int, int, str]:
        assert main(["fleet", "--connect", serve.endpoint, "--timeout", "3", "--secret-file",
                     str(serve.secret_file)]) == 0  # fmt: skip
        out = capsys.readouterr().out
        m = re.search(r"  watchdog: (\d+) client programs? \((\d+) device links?\), \d+ driving; made safe", out)
        assert m is not None, out
        return int(m.group(1)), int(m.group(2)), out

    programs, links, _ = watchdog()  # other tests of this module may hold clients of their own
    run = MiniRun("--config", str(serve.client_config), "--duration", "60", "--db", str(tmp_path / "d.sqlite"),
                  env={**os.environ, "PYTHONPATH": str(ROOT)})  # fmt: skip
    try:
        run.wait_for(r"committed user=default decisions=", timeout=60)
        during = watchdog()
    finally:
        run.proc.terminate()
        run.finish(30)
    assert during[:2] == (programs + 1, links + 8), during[2]
    out = during[2]
    head = out.splitlines()[0]
    assert "t_s" not in head and "phase exploration_1, user default (" in head and " %" in head, head

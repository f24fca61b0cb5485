"""``mini dms run`` and ``mini policy show``: the decision-making system on the robot of a config,
and what the robot learned.

- ``mini dms run [--config FILE] [--duration S] [--db FILE]``: the loop on the robot of a config;
- ``mini policy show [--user ID] [--db FILE]``: the policy table stored in a database.

The paper's experiment in simulated time (``mini sim ...``) is :mod:`dms.simulation.cli`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from dms.telemetry.session import add_arguments as add_telemetry_arguments
from mini_hw.cli.argtypes import finite_float

EXIT_USAGE = 2


def register(sub: Any) -> None:
    dms = sub.add_parser("dms", help="run the decision-making system on the robot")
    dms_sub = dms.add_subparsers(dest="dms_command", metavar="ACTION")
    dms.set_defaults(func=lambda args: _usage(dms))
    run = dms_sub.add_parser("run", help="run the loop on the robot of a config (camera perception), on the wall clock")
    run.add_argument("--config", metavar="FILE", help="robot config (default: every device a fake)")
    run.add_argument(
        "--duration", type=finite_float, metavar="S", help="stop after S seconds (default: until Ctrl-C)"
    )
    run.add_argument(
        "--db", metavar="FILE", default="mini-dms.sqlite", help="learning database (default ./mini-dms.sqlite)"
    )
    run.add_argument(
        "--user", metavar="ID", default="default", help="user id whose Q-table is used (default 'default')"
    )
    run.add_argument("--seed", type=int, help="seed of the action selection (default: random)")
    run.add_argument(
        "--save-every", type=finite_float, default=60.0, metavar="S", help="save the learning every S s"
    )
    run.add_argument("--verbose", action="store_true", help="print every decision")
    add_telemetry_arguments(run)
    run.set_defaults(func=run_dms_cmd)

    policy = sub.add_parser("policy", help="show what the robot learned")
    policy_sub = policy.add_subparsers(dest="policy_command", metavar="ACTION")
    policy.set_defaults(func=lambda args: _usage(policy))
    show = policy_sub.add_parser("show", help="print the learned policy table (Figure 8)")
    show.add_argument("--db", metavar="FILE", default="mini-dms.sqlite", help="database (default ./mini-dms.sqlite)")
    show.add_argument("--user", metavar="ID", help="only this user (default: every stored user)")
    show.add_argument("--config", metavar="FILE", help="robot config whose [dms] table describes the model")
    show.add_argument("--q", action="store_true", help="also print the Q values and visit counts")
    show.set_defaults(func=run_policy_show)


def _usage(p: argparse.ArgumentParser) -> int:
    p.print_help(sys.stderr)
    return EXIT_USAGE


def _fail(message: str) -> int:
    print(f"mini: {message}", file=sys.stderr)
    return EXIT_USAGE


def _params(config: str | None) -> Any:
    """The ``[dms]`` table of ``config`` (the defaults without one)."""
    from dms.params import DmsParams
    from mini_hw.config import load_config

    return load_config(config).section("dms", DmsParams)


def _dms_table(config: str | None) -> dict[str, Any]:
    """The raw ``[dms]`` table of the config (what a recording stores to be replayed)."""
    from mini_hw.config import load_config

    return dict(load_config(config).sections.get("dms", {}))


def _perception_params(config: str | None, kind: str) -> Any:
    """The ``[perception]`` table for the camera detector (None: its defaults, or not needed)."""
    if kind != "camera" or config is None:
        return None
    from dms.perception import PerceptionParams
    from mini_hw.config import load_config

    return load_config(config).section("perception", PerceptionParams)


def run_policy_show(args: argparse.Namespace) -> int:
    from dms.learning import policy_table_text
    from dms.store import PolicyStore, StoreError

    if not Path(args.db).exists():
        return _fail(f"{args.db}: no such database (run 'mini sim paper --db {args.db}' first)")
    try:
        params = _params(args.config)
        with PolicyStore(args.db) as store:
            ids = store.users()
            if args.user is not None:
                if args.user not in ids:
                    return _fail(f"{args.db}: no user {args.user!r} (users: {', '.join(ids) or 'none'})")
                ids = [args.user]
            from dms.policy import PolicyBook

            book = PolicyBook(params)
            for user_id in ids:
                learning = store.load_user(book, user_id)
                print(f"user {user_id}: phase {learning.schedule.phase.name} "
                      f"({learning.schedule.elapsed_s / 60:.1f} min in), {learning.decisions} decisions")  # fmt: skip
                print(policy_table_text(learning.table.learned_policy()))
                if args.q:
                    for m, p, a, q, n in learning.table.items():
                        print(f"  Q({m}, {p}, {a}) = {q:.3f}  visits {n}")
                print()
            if not ids:
                print(f"{args.db}: no user stored yet")
    except (ValueError, StoreError) as exc:
        return _fail(str(exc))
    return 0


def run_dms_cmd(args: argparse.Namespace) -> int:
    import contextlib
    import random

    from dms.run import run_on_robot
    from dms.sources import make_position_source
    from dms.store import PolicyStore, StoreError
    from mini_hw.config import load_config
    from mini_hw.robot import Robot

    if args.duration is not None and args.duration < 0:
        return _fail(f"--duration must be >= 0, got {args.duration}")
    if not args.save_every > 0:
        return _fail(f"--save-every must be > 0, got {args.save_every}")
    try:
        params = _params(args.config)
        cfg = load_config(args.config)
        robot = Robot.from_config(cfg)
        robot.open()
    except ValueError as exc:
        return _fail(str(exc))
    try:
        source = make_position_source("camera", robot, robot.clock,
                                      perception_params=_perception_params(args.config, "camera"))  # fmt: skip
        with PolicyStore(args.db) as store, contextlib.ExitStack() as sessions:
            rng = random.Random(args.seed)

            def start(loop: Any) -> None:
                from dms.telemetry.session import open_session

                sessions.enter_context(open_session(args, loop, _dms_table(args.config), robot=robot, kind="robot",
                                                    seed=args.seed, perception="camera"))  # fmt: skip

            last: list[str | None] = [None]

            def show(tick: Any) -> None:
                """With --verbose, one line each time the running action changes."""
                if args.verbose and tick.action != last[0]:
                    last[0] = tick.action
                    print(f"{tick.t:10.1f}  {tick.dominant or 'none':8} {tick.position.value:12} -> "
                          f"{tick.action or 'none'}", flush=True)  # fmt: skip

            loop = run_on_robot(robot, source, params, store=store, user_id=args.user, duration_s=args.duration,
                                save_every_s=args.save_every, rng=rng, on_tick=show, on_start=start)  # fmt: skip
            learning = loop.learning
            print(f"user {learning.user_id}: phase {learning.schedule.phase.name}, {learning.decisions} decisions; "
                  f"saved to {args.db}")  # fmt: skip
    except (ValueError, StoreError) as exc:
        return _fail(str(exc))
    finally:
        robot.close()
    return 0

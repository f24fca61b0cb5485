"""The simulated world of one run: a fake robot on a simulated clock, a simulated user, and the
position source that perceives them. :class:`~dms.simulation.sim.Simulation` (the paper's
experiment) and :class:`~dms.simulation.env.MiniDmsEnv` (the Gymnasium environment) both build it
here, so they face exactly the same world.
"""

from __future__ import annotations

from dataclasses import dataclass

from dms.params import DmsParams
from dms.perception import PerceptionParams
from dms.simulation.sources import make_simulated_source
from dms.user_position import UserPositionSource
from hal_fakes.robot import fake_robot
from hal_fakes.sim_user import SimParams, SimulatedUser, UserProfile
from mini_hw.clock import SimulatedClock
from mini_hw.robot import Robot


def user_profile(sim: SimParams, name: str) -> UserProfile:
    """The profile called ``name`` (a ``ValueError`` naming the known ones otherwise)."""
    if name not in sim.profiles:
        raise ValueError(f"unknown user profile {name!r} (profiles: {', '.join(sim.profiles)})")
    return sim.profiles[name]


@dataclass
class SimWorld:
    clock: SimulatedClock
    robot: Robot
    """The fake robot, open."""
    user: SimulatedUser
    source: UserPositionSource

    def close(self) -> None:
        self.robot.close()


def build_world(
    params: DmsParams,
    sim: SimParams,
    profile: str,
    *,
    user_name: str,
    user_seed: int,
    perception: str = "oracle",
    camera_seed: int = 0,
    perception_params: PerceptionParams | None = None,
) -> SimWorld:
    """A fresh world at time 0 with the user of ``profile`` (called ``user_name``).

    ``perception`` is the position source kind (``oracle`` or ``camera``), ``camera_seed`` the
    rendered sensor noise's seed, ``perception_params`` the detector's ``[perception]`` table.
    """
    clock = SimulatedClock()
    robot = fake_robot(clock)
    robot.open()
    try:
        return _populate(params, sim, profile, robot, clock, user_name, user_seed, perception, camera_seed,
                         perception_params)  # fmt: skip
    except BaseException:
        robot.close()  # a bad profile or perception kind leaves no device open
        raise


def _populate(
    params: DmsParams,
    sim: SimParams,
    profile: str,
    robot: Robot,
    clock: SimulatedClock,
    user_name: str,
    user_seed: int,
    perception: str,
    camera_seed: int,
    perception_params: PerceptionParams | None,
) -> SimWorld:
    user = SimulatedUser(
        robot,
        user_profile(sim, profile),
        seed=user_seed,
        name=user_name,
        room_distance_m=sim.room_distance_m,
        seated_distance_m=sim.seated_distance_m,
    )
    # The simulated user reacts to the paper's calls (when Attract attention is registered).
    attract = params.behaviours.get("attract_attention")
    user.robot_utterances = frozenset(getattr(attract, "utterances", ()))
    source = make_simulated_source(
        perception,
        robot,
        user,
        clock,
        confirm_s=params.confirm_s,
        perception_params=perception_params,
        frame_rate=1.0 / params.tick_s,
        seed=camera_seed,
    )
    return SimWorld(clock, robot, user, source)

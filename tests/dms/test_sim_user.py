"""The simulated user reacts to the robot only through the fakes."""

from __future__ import annotations

import pytest

from hal_fakes.sim_user import SimParams, SimulatedUser, UserProfile, builtin_profiles
from hal_fakes.world.scene import SceneProvider
from mini_hw.clock import SimulatedClock
from mini_hw.devices.eyes import Expression
from mini_hw.robot import Robot

CALL = "Someone wants to play with me?"


def live(user: SimulatedUser, clock: SimulatedClock, seconds: int) -> list[str]:
    places = []
    for _ in range(seconds):
        clock.advance(1.0)
        user.update(clock.now())
        places.append(user.place)
    return places


def quiet(**kw: object) -> UserProfile:
    """A user who does nothing on their own initiative."""
    base: dict[str, object] = {"wander_mean_s": 0.0, "touch_mean_s": 0.0, "speech_mean_s": 0.0}
    base.update(kw)
    return UserProfile(**base)  # type: ignore[arg-type]


def test_is_a_scene_provider(fake_robot: Robot) -> None:
    user = SimulatedUser(fake_robot, quiet(), seed=1)
    assert isinstance(user, SceneProvider)
    assert not user.scene(0.0).present


def test_comes_and_sits_when_called(fake_robot: Robot, sim_clock: SimulatedClock) -> None:
    user = SimulatedUser(fake_robot, quiet(answer_call_p=1.0), seed=1)
    live(user, sim_clock, 5)
    assert user.place == "away"
    fake_robot.speaker.say(CALL)
    places = live(user, sim_clock, 20)
    assert "room" in places and places[-1] == "seated"
    scene = user.scene(sim_clock.now())
    assert scene.present and scene.seated and scene.distance_m <= 1.5


def test_ignores_other_speech_and_calls_when_unwilling(fake_robot: Robot, sim_clock: SimulatedClock) -> None:
    user = SimulatedUser(fake_robot, quiet(answer_call_p=0.0), seed=1)
    fake_robot.speaker.say(CALL)
    fake_robot.speaker.say("Well done!")
    assert set(live(user, sim_clock, 30)) == {"away"}


def test_plays_the_game_on_the_tablet(fake_robot: Robot, sim_clock: SimulatedClock) -> None:
    user = SimulatedUser(fake_robot, quiet(start="seated", play_p=1.0, correct_p=1.0), seed=2)
    cid = fake_robot.tablet.show_question("2 + 2?", ("3", "4"), correct=1)
    live(user, sim_clock, 15)
    events = fake_robot.tablet.poll_events()
    assert len(events) == 1 and events[0].content_id == cid and events[0].choice == 1
    assert user.playing
    fake_robot.tablet.show_text("Thanks!")
    live(user, sim_clock, 1)
    assert not user.playing


def test_a_user_who_never_plays_gets_up(fake_robot: Robot, sim_clock: SimulatedClock) -> None:
    user = SimulatedUser(fake_robot, quiet(start="seated", play_p=0.0), seed=2)
    fake_robot.tablet.show_question("2 + 2?", ("3", "4"), correct=1)
    live(user, sim_clock, 10)
    assert user.place == "room"
    assert fake_robot.tablet.poll_events() == []


def test_moves_at_random_while_the_robot_sleeps(fake_robot: Robot, sim_clock: SimulatedClock) -> None:
    user = SimulatedUser(fake_robot, quiet(start="room", sleep_move_mean_s=5.0), seed=3)
    assert set(live(user, sim_clock, 60)) == {"room"}  # awake robot, quiet user: stays
    fake_robot.eyes.show(Expression.CLOSED)
    places = live(user, sim_clock, 120)
    assert len(set(places)) > 1
    # One step at a time: never from away straight to seated.
    for a, b in zip(places, places[1:], strict=False):
        assert {a, b} != {"away", "seated"}


def test_touches_and_speaks_while_seated(fake_robot: Robot, sim_clock: SimulatedClock) -> None:
    user = SimulatedUser(fake_robot, quiet(start="seated", touch_mean_s=20.0, speech_mean_s=20.0), seed=4)
    live(user, sim_clock, 300)
    assert any(e.touched for e in fake_robot.touch.poll_events())
    assert fake_robot.voice.poll_events()


def test_same_seed_same_life(sim_clock: SimulatedClock) -> None:
    from hal_fakes.robot import fake_robot

    def life(seed: int) -> list[str]:
        clock = SimulatedClock()
        robot = fake_robot(clock)
        robot.open()
        user = SimulatedUser(robot, UserProfile(wander_mean_s=20.0), seed=seed)
        try:
            return live(user, clock, 600)
        finally:
            robot.close()

    assert life(5) == life(5)
    assert life(5) != life(6)


def test_profile_validation() -> None:
    with pytest.raises(ValueError, match="answer_call_p"):
        UserProfile(answer_call_p=1.5)
    with pytest.raises(ValueError, match="walk_s"):
        UserProfile(walk_s=(5.0, 1.0))
    with pytest.raises(ValueError, match="profile"):
        SimParams(profile="nobody")
    assert {"student", "never_plays"} <= set(builtin_profiles())


def test_device_errors_do_not_break_the_user(fake_robot: Robot, sim_clock: SimulatedClock) -> None:
    user = SimulatedUser(fake_robot, quiet(start="seated", play_p=1.0), seed=1)
    fake_robot.tablet.show_question("2 + 2?", ("3", "4"), correct=1)
    live(user, sim_clock, 1)
    fake_robot.tablet.close()  # the answer will hit a closed device
    live(user, sim_clock, 15)
    assert user.errors >= 1 and user.place == "seated"


def test_leaves_after_a_game_when_told_to(fake_robot: Robot, sim_clock: SimulatedClock) -> None:
    user = SimulatedUser(
        fake_robot, quiet(start="seated", play_p=1.0, leave_after_game_p=1.0, linger_s=(2.0, 2.0)), seed=2
    )
    fake_robot.tablet.show_question("2 + 2?", ("3", "4"), correct=1)
    live(user, sim_clock, 12)
    fake_robot.tablet.show_text("Thanks!")
    places = live(user, sim_clock, 30)
    assert places[0] == "seated" and places[-1] == "away"

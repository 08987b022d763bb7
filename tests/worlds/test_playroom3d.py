"""Playroom3D: the furniture's joints, observation, contact, tasks and success tests, goal demos, play, LeRobot wiring.

Real pybullet physics throughout. The fast tests replay one seed of one task per primitive kind
(the other tasks' replays are slow); the 50-seed goal sweep,
``check_env`` and a full play episode are ``@pytest.mark.slow``; the smoke benchmark is in
test_benchmark.py with the other worlds'.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import plato_lerobot  # noqa: F401  (registers the gym ids and LeRobot env types)
from plato_lerobot import features as F
from plato_lerobot.worlds import registry
from plato_lerobot.worlds.panda.block_primitives import Choice
from plato_lerobot.worlds.playroom3d import furniture as room, primitives as prims
from plato_lerobot.worlds.playroom3d.env import TASKS, Playroom3DEnv

from rollouts import idle_succeeds, replay

SPEC = registry.world("playroom3d")


@pytest.fixture(scope="module")
def free_env():
    env = Playroom3DEnv(render_mode=None)
    yield env
    env.close()


def test_registry_entry_names_every_feature():
    names = SPEC.environment_state_names
    assert names[room.DRAWER_Q :] == ("drawer_q", "drawer_qd", "cabinet_q", "cabinet_qd")
    assert SPEC.object_dim == len(names) == 19 and SPEC.agent_dim == 15 and SPEC.action_dim == 7
    assert list(TASKS) == [
        "push_left",
        "push_right",
        "cabinet_open",
        "cabinet_close",
        "drawer_open",
        "drawer_close",
        "to_cabinet",
        "to_drawer",
        "from_cabinet",
        "from_drawer",
    ]
    assert gym.spec("plato/Playroom3D-v0").entry_point == SPEC.entry_point


def test_reset_starts_drawer_and_cabinet_fully_open_or_closed(free_env):
    low, high = room.start_area()
    drawer, cabinet = set(), set()
    for seed in range(4):
        obs, info = free_env.reset(seed=seed)
        state = obs[F.ENV_ENVIRONMENT_STATE]
        assert state.shape == (19,) and state.dtype == np.float32 and np.all(obs[F.ENV_GOAL] == 0)
        assert np.all(state[0:2] >= low - 0.005) and np.all(state[0:2] <= high + 0.005)
        assert abs(state[2] - (room.DESK_TOP_Z + state[14] / 2)) < 0.004, "the block rests on the desk"
        drawer.add(round(float(state[room.DRAWER_Q]), 3))
        cabinet.add(round(float(state[room.CABINET_Q]), 3))
        assert abs(state[room.DRAWER_QD]) < 0.01 and abs(state[room.CABINET_QD]) < 0.01
        assert not info[F.INFO_CONTACT]
    assert drawer == {0.0, round(room.DRAWER_TRAVEL, 3)} and cabinet == {0.0, round(room.CABINET_CLOSED_Q, 3)}


def drive_joints_past_their_ends(env) -> dict:
    obs, _ = env.reset(seed=0)
    for body, speed in ((env.drawer, -1.0), (env.cabinet, 3.0)):
        env.bullet.setJointMotorControl2(body, 0, 0, targetVelocity=speed, force=50.0)  # 0 = VELOCITY_CONTROL
    for _ in range(15):
        obs, *_ = env.step(env.unwrapped.still_action())
    return obs


def test_joints_stop_at_their_limits_and_desk_contact_does_not_count(free_env):
    state = drive_joints_past_their_ends(free_env)[F.ENV_ENVIRONMENT_STATE]
    assert -0.002 < state[room.DRAWER_Q] < 0.002, "drawer fully out, not beyond"
    assert abs(state[room.CABINET_Q] - room.CABINET_CLOSED_Q) < 0.01, "door stops at closed"
    # The fingers pressed onto the bare desk, at the first spot where they touch the desk and nothing else
    # (where the box and the door stand differs in the last digits between machines' physics).
    b, robot = free_env.bullet, free_env.robot.body
    for x in (0.30, 0.22, 0.26, 0.34):
        obs = drive_joints_past_their_ends(free_env)
        target = free_env.still_action()
        target[0:3] = (x, 0.0, room.DESK_TOP_Z - 0.01)
        for _ in range(40):
            obs, _, _, _, info = free_env.step(target)
        touched = {contact[2] for contact in b.getContactPoints(bodyA=robot)}
        if touched == {free_env.table}:
            assert not info[F.INFO_CONTACT], "desk contact is not an interaction"
            return
    raise AssertionError("the fingers never pressed on the bare desk alone")


def test_success_thresholds():
    goal = np.zeros(19, np.float32)
    goal[0:3], goal[12:15] = (0.3, 0.0, 0.3), 0.04
    goal[room.DRAWER_Q], goal[room.CABINET_Q] = 0.01, 0.05
    cases = {
        "push_right": (0, 0.024, 0.026),
        "to_cabinet": (1, 0.024, 0.026),
        "to_drawer": (2, 0.049, 0.051),
        "from_cabinet": (0, 0.049, 0.051),
        "drawer_open": (room.DRAWER_Q, 0.019, 0.021),
        "cabinet_close": (room.CABINET_Q, np.deg2rad(9.9), np.deg2rad(10.1)),
    }
    for task, (index, inside, outside) in cases.items():
        env = Playroom3DEnv(task=task, render_mode=None)  # no reset: the test is pure arithmetic
        near, far = goal.copy(), goal.copy()
        near[index] += inside
        far[index] -= outside
        assert env.is_success(near, goal) and not env.is_success(far, goal), task
        if env.task_spec.criterion != "position":  # a joint task ignores where the block is
            moved = goal.copy()
            moved[0] += 0.3
            assert env.is_success(moved, goal)


def test_preconditions_of_the_primitives(free_env):
    obs, _ = free_env.reset(seed=0)
    scene = prims.PlayroomScene.from_obs(obs)

    def names(**changes):
        from dataclasses import replace

        return {c.name for c in prims.feasible_choices(replace(scene, **changes))}

    far_left = np.array([0.25, 0.06, scene.obj_pos[2]])
    closed = names(obj_pos=far_left, drawer_q=room.DRAWER_CLOSED_Q, cabinet_q=room.CABINET_CLOSED_Q)
    assert closed == {"push_right", "drawer_open", "cabinet_open"}
    opened = names(obj_pos=far_left, drawer_q=room.DRAWER_OPEN_Q, cabinet_q=room.CABINET_OPEN_Q)
    assert opened == {"push_right", "to_drawer", "to_cabinet", "drawer_close", "cabinet_close"}
    in_drawer = np.array([room.DRAWER_X, 0.22, room.DRAWER_FLOOR_Z + 0.02])
    assert "from_drawer" in names(obj_pos=in_drawer, drawer_q=room.DRAWER_OPEN_Q)
    stuck = np.array([room.DRAWER_X, room.DESK_Y[1] + 0.01, room.DRAWER_FLOOR_Z + 0.02])
    assert "from_drawer" not in names(obj_pos=stuck, drawer_q=room.DRAWER_OPEN_Q), "under the desk: stuck"
    in_cabinet = np.array([*room.CABINET_INTERIOR_CENTER, room.DESK_TOP_Z + 0.02])
    assert "from_cabinet" in names(obj_pos=in_cabinet, cabinet_q=room.CABINET_OPEN_Q)
    assert "from_cabinet" not in names(obj_pos=in_cabinet, cabinet_q=room.CABINET_CLOSED_Q)
    in_sweep = np.array([0.42, 0.06, scene.obj_pos[2]])  # where the door swings
    assert not any(n.startswith("cabinet") for n in names(obj_pos=in_sweep))
    weights = prims.choice_weights(
        [Choice("push", "left"), Choice("push", "right"), Choice("to", "drawer"), Choice("drawer", "close")],
        previous=Choice("drawer", "open"),
    )
    np.testing.assert_allclose(weights, [0.25, 0.25, 2.0, 0.3])


# One task per kind of primitive in the default suite; the others' exact replays are slow tests.
SAMPLE_TASKS = ("push_right", "cabinet_close", "drawer_open", "to_cabinet", "from_drawer")  # to_cabinet idles too


@pytest.mark.parametrize("task", [t if t in SAMPLE_TASKS else pytest.param(t, marks=pytest.mark.slow) for t in TASKS])
def test_goal_demo_replay_succeeds(task):
    """Each task's goal demo, replayed from the restored start, succeeds and ends exactly at the goal; idling fails (1 task)."""
    env = Playroom3DEnv(task=task, render_mode=None)
    obs, info = env.reset(seed=0)
    assert not info[F.INFO_IS_SUCCESS] and len(env.goal_demo) and env.max_steps == len(env.goal_demo) + 50
    start, goal = obs[F.ENV_ENVIRONMENT_STATE].copy(), env.goal.copy()
    if task == "from_drawer":
        assert room.block_in_drawer(start[0:3], start[room.DRAWER_Q])
    if task == "to_drawer":
        assert room.block_in_drawer(goal[0:3], goal[room.DRAWER_Q]), "the goal block lies in the drawer"
    if task == "to_cabinet":
        assert room.block_in_cabinet(goal[0:3])
    if task == "drawer_open":
        assert room.drawer_normalized(goal[room.DRAWER_Q]) > 0.85 > room.drawer_normalized(start[room.DRAWER_Q])
    if task == "cabinet_close":
        assert room.cabinet_normalized(goal[room.CABINET_Q]) < 0.15 < room.cabinet_normalized(start[room.CABINET_Q])
    successes, contacts = [], []
    for action in env.goal_demo:
        obs, _, _, _, info = env.step(action)  # on past the first success
        successes.append(info[F.INFO_IS_SUCCESS])
        contacts.append(info[F.INFO_CONTACT])
    assert any(successes)
    # The restore is exact to rounding: in from_cabinet the resting block's velocities and tilt, ~1e-17 on the
    # desk's default contact, differ by up to 4e-17 between the goal's run and this one; positions agree exactly.
    np.testing.assert_allclose(obs[F.ENV_ENVIRONMENT_STATE], goal, rtol=0, atol=1e-12)
    assert any(contacts), "the robot touches the block, the drawer or the door"
    if task == "to_cabinet":
        assert not idle_succeeds(env, 0, goal)
    env.close()


@pytest.mark.slow  # default suite under 15 minutes on 2 cores; `make test-all` runs it
def test_a_rarely_feasible_task_still_gets_a_goal():
    """cabinet_open can start in ~5 % of draws; seed 100019 found none in the base's 100 attempts."""
    env = gym.make("plato/Playroom3D-v0", task="cabinet_open", render_mode=None)
    env.reset(seed=100_019)
    assert len(env.unwrapped.goal_demo) > 0 and env.unwrapped.max_steps > len(env.unwrapped.goal_demo)


def test_block_in_the_drawer_rides_along_until_touched(free_env):
    free_env.object.start_in = "drawer"  # free play, the block starting in the drawer (as for from_drawer)
    try:
        obs, _ = free_env.reset(seed=0)
    finally:
        free_env.object.start_in = "free"
    assert room.block_in_drawer(obs[F.ENV_ENVIRONMENT_STATE][0:3], obs[F.ENV_ENVIRONMENT_STATE][room.DRAWER_Q])
    for _ in range(5):
        obs, *_ = free_env.step(free_env.unwrapped.still_action())
    assert free_env.carrying, "glued after 20 substeps of drawer contact"
    b, before = free_env.bullet, obs[F.ENV_ENVIRONMENT_STATE].copy()
    speed = 0.3 if before[room.DRAWER_Q] < room.DRAWER_TRAVEL / 2 else -0.3  # toward the far end
    b.setJointMotorControl2(free_env.drawer, 0, 0, targetVelocity=speed, force=50.0)
    for _ in range(3):
        obs, *_ = free_env.step(free_env.unwrapped.still_action())
    after = obs[F.ENV_ENVIRONMENT_STATE]
    travel = after[room.DRAWER_Q] - before[room.DRAWER_Q]  # +q moves the drawer toward -y
    assert abs(travel) > 0.05 and abs((before[1] - after[1]) - travel) < 0.003, "the block moved with the drawer"
    free_env.reset(seed=0)
    assert not free_env.carrying, "a reset starts unglued"


@pytest.mark.parametrize("released_contact", [False, True])
def test_the_block_stays_on_the_desk_while_the_hand_presses_the_door(released_contact, monkeypatch):
    """Play episode 73 of seed 0: the hand comes down on the block just in front of the closed cabinet
    door and hits the door. On the released soft surface contact the block then fell through the desk
    (the recorded episode ended after 16 frames); the desk's own contact holds it."""
    from plato_lerobot.play.demonstrator import ScriptedPlay

    monkeypatch.setattr(room, "RELEASED_SURFACE_CONTACT", released_contact)
    env = Playroom3DEnv(render_mode=None)
    obs, _ = env.reset(seed=73)
    play = ScriptedPlay("playroom3d", np.random.default_rng([0, 73]))
    play.reset(obs)
    touched_door, lowest = False, np.inf
    for _ in range(30):
        obs, _, _, truncated, _ = env.step(play.act(obs))
        touched_door |= bool(env.bullet.getContactPoints(bodyA=env.robot.body, bodyB=env.cabinet))
        lowest = min(lowest, obs[F.ENV_ENVIRONMENT_STATE][2])
        if truncated:
            break
    env.close()
    assert touched_door, "the scene no longer reproduces the hand on the door"
    resting = room.DESK_TOP_Z + obs[F.ENV_ENVIRONMENT_STATE][14] / 2
    assert truncated == released_contact and (lowest < resting - 0.05) == released_contact


def test_bad_input_and_blowup(free_env):
    with pytest.raises(ValueError, match="Unknown Playroom3DEnv task 'push_forward'.*drawer_open"):
        Playroom3DEnv(task="push_forward")
    obs, _ = free_env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(7,\)"):
        free_env.step(np.zeros(3, np.float32))
    with pytest.raises(ValueError, match="NaN"):
        free_env.step(np.array([np.nan] * 7, np.float32))
    free_env.bullet.resetBasePositionAndOrientation(free_env.box, [0.4, 0.9, 0.1], [0, 0, 0, 1])  # off the desk
    obs, _, terminated, truncated, info = free_env.step(free_env.unwrapped.still_action())
    assert truncated and not terminated and info[F.INFO_BLOWUP]
    assert all(np.all(np.isfinite(v)) for v in obs.values())


def test_lerobot_env_type_takes_one_a_list_or_all():
    from lerobot.envs.configs import EnvConfig

    cls = EnvConfig.get_choice_class("plato_playroom3d")
    assert cls(task="all").task_names() == list(TASKS)
    assert cls(task="drawer_open, to_cabinet").task_names() == ["drawer_open", "to_cabinet"]
    config = cls(task="cabinet_close", fixed_mass=True)
    assert config.gym_id == "plato/Playroom3D-v0" and config.gym_kwargs["task"] == "cabinet_close"
    assert config.gym_kwargs["fixed_mass"] and config.features["environment_state"].shape == (19,)
    with pytest.raises(ValueError, match="push_forward"):
        cls(task="push_forward").task_names()


def test_record_and_keyboard_by_world_name(tmp_path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from plato_lerobot.scripts import plato_teleop
    from plato_lerobot.scripts.plato_record import main

    main(
        [
            "--world",
            "playroom3d",
            "--episodes",
            "1",
            "--root",
            str(tmp_path / "ds"),
            "--repo-id",
            "local/pr3d",
            "--max-episode-steps",
            "25",
        ]
    )
    dataset = LeRobotDataset("local/pr3d", root=tmp_path / "ds")
    assert dataset.meta.total_episodes == 1 and 0 < dataset.meta.total_frames <= 25
    assert dataset.features[F.OBS_ENV_STATE]["shape"] == (19,) and dataset.meta.robot_type == "playroom3d"
    assert "Playroom3D play data" in (tmp_path / "ds" / "README.md").read_text()
    plato_teleop.main(["--world", "playroom3d", "--max-steps", "2"])  # plato-teleop: the 3D keyboard player


@pytest.mark.slow
def test_check_env():
    from gymnasium.utils.env_checker import check_env

    check_env(Playroom3DEnv(), skip_render_check=False)


@pytest.mark.slow
@pytest.mark.parametrize("task", list(TASKS))
def test_goal_demo_replay_50_seeds(task):
    """>= 95 % of the goal demos replay to success over 50 seeds; doing nothing never succeeds (5 seeds)."""
    env, idle_env = Playroom3DEnv(task=task, render_mode=None), Playroom3DEnv(task=task, render_mode=None)
    successes = idle = 0
    for seed in range(50):
        env.reset(seed=seed)
        successes += bool(replay(env, env.goal_demo)[1].get(F.INFO_IS_SUCCESS))
        if seed < 5:
            idle += idle_succeeds(idle_env, seed, env.goal)
    env.close()
    idle_env.close()
    assert successes >= 0.95 * 50 and idle == 0


@pytest.mark.slow
def test_scripted_play_plays_every_kind_with_contact():
    from plato_lerobot.play.demonstrator import ScriptedPlay

    env = Playroom3DEnv(render_mode=None)
    play = ScriptedPlay("playroom3d", np.random.default_rng(0))
    assert play.chain_length == prims.CHAIN_LENGTH
    contact = dict.fromkeys(prims.library.KINDS, 0)
    # The desk has no walls (released): a block pushed off it ends the episode; what must not happen is a
    # blow-up. (The falls seen before were through the desk, on the released soft contact: 8 of 45 replayed
    # play episodes, none since; docs/notes.md, "Blocks through the desk".)
    for seed in range(8):
        obs, _ = env.reset(seed=seed)
        play.reset(obs)
        while (action := play.act(obs)) is not None:
            obs, _, _, truncated, info = env.step(action)
            contact[play.primitive.choice.kind] += info[F.INFO_CONTACT]
            if truncated:
                assert np.all(np.isfinite(obs[F.ENV_ENVIRONMENT_STATE])), "a blow-up, not a fall"
                assert obs[F.ENV_ENVIRONMENT_STATE][2] < room.DESK_TOP_Z, "ended early with the block on the desk"
                break
        if all(contact.values()):
            break
    assert all(contact.values()), contact
    env.close()

"""Block3D-Flat and Block3D-Platforms: gymnasium conformance, control, tasks and goal generation, LeRobot wiring.

The 50-seed goal-replay sweeps are ``@pytest.mark.slow`` (about 2 s per seed and task on one core);
the default suite replays 2 seeds per task.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import plato_lerobot  # noqa: F401  (registers the gym ids and LeRobot env types)
from plato_lerobot import features as F
from plato_lerobot.play.demonstrator import ScriptedPlay
from plato_lerobot.scripts import plato_record
from plato_lerobot.worlds.block3d_flat.env import Block3DFlatEnv
from plato_lerobot.worlds.block3d_platforms.env import Block3DPlatformsEnv
from plato_lerobot.worlds.panda import tabletop as base
from plato_lerobot.worlds.panda.objects import ObjectStart
from plato_lerobot.worlds.panda.tabletop import StartState

from rollouts import idle_succeeds, replay

WORLD_TASKS = [(Block3DFlatEnv, t) for t in Block3DFlatEnv.TASKS] + [
    (Block3DPlatformsEnv, t) for t in Block3DPlatformsEnv.TASKS
]
IDS = [f"{cls.WORLD_NAME}-{task}" for cls, task in WORLD_TASKS]


def test_check_env():
    check_env(Block3DFlatEnv(), skip_render_check=False)


def test_gym_make_and_observation_layout():
    env = gym.make("plato/Block3D-Platforms-v0", task="push_left", render_mode=None)
    obs, info = env.reset(seed=3)
    assert obs[F.ENV_AGENT_POS].shape == (15,) and obs[F.ENV_AGENT_POS].dtype == np.float32
    assert obs[F.ENV_ENVIRONMENT_STATE].shape == (15,) and obs[F.ENV_GOAL].shape == (15,)
    assert np.all(obs[F.ENV_GOAL][12:15] == obs[F.ENV_ENVIRONMENT_STATE][12:15])  # same box
    assert set(info) >= {F.INFO_CONTACT, F.INFO_IS_SUCCESS}
    # Gripper pointing down, on the wrap-free Euler chart: roll ~ pi, yaw in [-3pi/2, pi/2).
    assert abs(obs[F.ENV_AGENT_POS][3] - np.pi) < 0.1 and -1.5 * np.pi <= obs[F.ENV_AGENT_POS][5] < 0.5 * np.pi
    env.close()
    free = gym.make("plato/Block3D-Flat-v0", render_mode=None)
    free_obs, _ = free.reset(seed=3)
    assert np.all(free_obs[F.ENV_GOAL] == 0)
    free.close()


def check_replay(cls, task, seeds, idle_seeds):
    env, idle_env = cls(task=task, render_mode=None), cls(task=task, render_mode=None)
    successes, idle_successes = 0, 0
    for seed in seeds:
        env.reset(seed=seed)
        demo = env.goal_demo
        assert demo.ndim == 2 and demo.shape[1] == 7 and len(demo) > 0
        assert env.max_steps == len(demo) + base.EXTRA_EVAL_STEPS
        successes += bool(replay(env, demo)[1].get(F.INFO_IS_SUCCESS))
        if seed in idle_seeds:  # doing nothing, from the very same start and goal
            idle_successes += idle_succeeds(idle_env, seed, env.goal)
    env.close()
    idle_env.close()
    return successes, idle_successes


@pytest.mark.parametrize(("cls", "task"), WORLD_TASKS, ids=IDS)
def test_goal_demo_replay_succeeds(cls, task):
    successes, idle = check_replay(
        cls, task, seeds=range(2), idle_seeds={0} if task in ("push_left", "rotate_pos", "lift_right") else set()
    )
    assert successes == 2 and idle == 0


@pytest.mark.slow
@pytest.mark.parametrize(("cls", "task"), WORLD_TASKS, ids=IDS)
def test_goal_demo_replay_50_seeds(cls, task):
    """Replaying the goal's waypoints from the restored start must reach the goal (>= 99 %); idling never does."""
    successes, idle = check_replay(cls, task, seeds=range(50), idle_seeds=set(range(5)))
    assert successes >= 0.99 * 50 and idle == 0


def test_restore_is_bit_exact():
    """The goal demo replayed in full from the restored start ends exactly at the goal state."""
    env = Block3DFlatEnv(task="rotate_neg", render_mode=None)
    env.reset(seed=4)
    for action in env.goal_demo:
        obs, *_ = env.step(action)  # keep stepping past the first success
    np.testing.assert_array_equal(obs[F.ENV_ENVIRONMENT_STATE], env.goal)
    env.close()


def test_success_criteria_thresholds():
    flat = Block3DFlatEnv.TASKS
    goal = np.zeros(15, np.float32)
    goal[0:3], goal[8], goal[12:15] = (0.4, 0.1, 0.3), 0.5, 0.04
    near, far = goal.copy(), goal.copy()
    near[2] += 0.024
    far[0] += 0.026
    assert base.is_success(flat["push_left"], near, goal) and not base.is_success(flat["push_left"], far, goal)
    turned = goal.copy()
    turned[8] += np.deg2rad(14.0)
    assert base.is_success(flat["rotate_pos"], turned, goal)
    turned[8] += np.deg2rad(2.0)
    assert not base.is_success(flat["rotate_pos"], turned, goal)
    wrapped = goal.copy()
    wrapped[8] += 2 * np.pi
    assert base.is_success(flat["rotate_neg"], wrapped, goal)


def test_waypoint_control_tracks_with_speed_cap():
    """The P-law caps the set-point speed at 0.4 m/s; the OSC reaches a held waypoint within millimetres."""
    env = Block3DFlatEnv(render_mode=None)
    obs, _ = env.reset(seed=1)
    start = obs[F.ENV_AGENT_POS][0:3].copy()
    target = env.still_action()
    target[0:3] = start + np.array([0.15, -0.05, -0.1])
    target[5] += 0.5  # turn the gripper
    speeds = []
    for _ in range(25):
        obs, *_ = env.step(target)
        speeds.append(np.linalg.norm(obs[F.ENV_AGENT_POS][6:9]))
    assert max(speeds) < 0.45
    np.testing.assert_allclose(obs[F.ENV_AGENT_POS][0:3], target[0:3], atol=0.003)
    assert abs(obs[F.ENV_AGENT_POS][5] - target[5]) < 0.02 and abs(obs[F.ENV_AGENT_POS][3] - np.pi) < 0.02
    target[6] = 255.0  # close the gripper (nothing between the fingers)
    for _ in range(25):
        obs, *_ = env.step(target)
    assert obs[F.ENV_AGENT_POS][12] > 240
    env.close()


def test_bad_input_gets_clear_errors():
    with pytest.raises(ValueError, match="Unknown Block3DFlatEnv task 'lift_left'.*push_left"):
        Block3DFlatEnv(task="lift_left")
    env = Block3DFlatEnv(render_mode=None)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(7, np.float32))
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(7,\)"):
        env.step(np.zeros(3, np.float32))
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.array([np.nan] * 7, np.float32))
    env.close()


class ScriptedStarts(Block3DFlatEnv):
    """Block3D-Flat whose start sampler replays a given list (to exercise the rejection rule)."""

    def __init__(self, starts):
        super().__init__(render_mode=None)
        self.starts = list(starts)

    def _draw_start(self):
        return self.starts.pop(0)


def test_reset_rejects_bad_starts_and_settles():
    q = tuple(base.REST_Q)
    good = StartState(q, ObjectStart((0.45, 0.15, 0.31), 0.3, (0.04, 0.03, 0.05), 0.1))
    off_table = StartState(q, ObjectStart((0.45, 0.7, 0.31), 0.3, (0.04, 0.03, 0.05), 0.1))  # falls off
    wall_top = base.TABLE_TOP_Z + base.WALL_Z_OFFSET + base.WALL_HEIGHT / 2
    on_wall = StartState(
        q, ObjectStart((0.45, 0.3556, wall_top + 0.026), 0.0, (0.03, 0.03, 0.05), 0.1)
    )  # not on the surface
    env = ScriptedStarts([off_table, on_wall, good])
    obs, _ = env.reset(seed=0)
    assert env.starts == []
    state = obs[F.ENV_ENVIRONMENT_STATE]
    assert abs(state[0] - 0.45) < 0.002 and abs(state[1] - 0.15) < 0.002
    assert abs(state[2] - (base.TABLE_TOP_Z + 0.025)) < 0.003, "the box rests on the table"
    assert np.all(np.abs(state[3:6]) < 0.01), "the box is at rest after settling"
    env.close()


def test_random_starts_and_masses():
    env = Block3DPlatformsEnv(render_mode=None)
    sizes, masses, ee = [], [], []
    for seed in range(8):
        obs, _ = env.reset(seed=seed)
        sizes.append(obs[F.ENV_ENVIRONMENT_STATE][12:15])
        masses.append(env.box_mass)
        ee.append(obs[F.ENV_AGENT_POS][0:3])
        low, high = env._start_box()
        assert np.all(obs[F.ENV_ENVIRONMENT_STATE][0:2] >= low - 0.005) and np.all(
            obs[F.ENV_ENVIRONMENT_STATE][0:2] <= high + 0.005
        )
    sizes, ee = np.array(sizes), np.array(ee)
    assert sizes.min() >= 0.025 and sizes.max() <= 0.055 and len(np.unique(sizes)) == sizes.size
    assert len(set(masses)) == 8 and min(masses) >= 0.05 and max(masses) <= 0.15
    assert np.ptp(ee[:, 0]) > 0.03 and np.allclose(ee[:, 2], base.TABLE_TOP_Z + base.START_HEIGHT, atol=0.01)
    env.close()
    fixed = Block3DFlatEnv(fixed_mass=True, render_mode=None)
    fixed.reset(seed=0)
    assert fixed.box_mass == base.RELEASED_BOX_MASS
    fixed.close()


def test_seeding_is_reproducible():
    a, b = (
        Block3DPlatformsEnv(task="lift_left", render_mode=None),
        Block3DPlatformsEnv(task="lift_left", render_mode=None),
    )
    b.reset(seed=5)  # a different history before the same seed
    obs_a, _ = a.reset(seed=11)
    obs_b, _ = b.reset(seed=11)
    for key in obs_a:
        np.testing.assert_array_equal(obs_a[key], obs_b[key])
    np.testing.assert_array_equal(a.goal_demo, b.goal_demo)
    a.close()
    b.close()


@pytest.mark.parametrize(
    ("world", "kinds"), [("block3d_flat", ("push", "top_rotate")), ("block3d_platforms", ("push", "lift"))]
)
def test_demonstrator_produces_interactions_of_every_primitive(world, kinds):
    assert_play_touches_with_every_kind(world, kinds, seeds=6)


def assert_play_touches_with_every_kind(world: str, kinds: tuple[str, ...], seeds: int) -> None:
    """Scripted play over up to ``seeds`` episodes has contact frames in a primitive of each kind."""
    env = gym.make(plato_lerobot.worlds.WORLDS[world].gym_id, render_mode=None).unwrapped
    play = ScriptedPlay(world, np.random.default_rng(0))
    contact_frames = dict.fromkeys(kinds, 0)
    for seed in range(seeds):
        obs, _ = env.reset(seed=seed)
        play.reset(obs)
        while (action := play.act(obs)) is not None:
            kind = play.primitive.choice.kind
            obs, _, _, truncated, info = env.step(action)
            contact_frames[kind] += info[F.INFO_CONTACT]
            assert not truncated
        if all(contact_frames.values()):
            break
    assert all(count > 0 for count in contact_frames.values()), contact_frames
    env.close()


def test_physics_blowup_truncates_cleanly():
    env = Block3DFlatEnv(task="push_right", render_mode=None)
    obs, _ = env.reset(seed=0)
    env.bullet.resetBasePositionAndOrientation(env.box, [0.4, 0.9, 0.1], [0, 0, 0, 1])  # fell off the table
    obs, _, terminated, truncated, info = env.step(env.unwrapped.still_action())
    assert truncated and not terminated and info[F.INFO_BLOWUP] and not info[F.INFO_IS_SUCCESS]
    assert all(np.all(np.isfinite(v)) for v in obs.values())
    env.reset(seed=0)
    env.object_state = lambda: np.full(15, np.nan, np.float32)  # NaN physics
    obs, _, _, truncated, info = env.step(env.unwrapped.still_action())
    assert truncated and info[F.INFO_BLOWUP] and all(np.all(np.isfinite(v)) for v in obs.values())
    env.close()


def test_render_rgb_array():
    env = Block3DPlatformsEnv(render_size=64)
    env.reset(seed=0)
    image = env.render()
    assert image.shape == (64, 64, 3) and image.dtype == np.uint8
    assert len(np.unique(image.reshape(-1, 3), axis=0)) > 10
    env.close()
    headless = Block3DFlatEnv(render_mode=None)  # no visual meshes loaded: nothing to draw
    headless.reset(seed=0)
    assert headless.render() is None
    headless.close()


def test_lerobot_env_factory_and_one_rollout_step():
    import torch
    from lerobot.envs.configs import EnvConfig
    from lerobot.envs.factory import make_env
    from lerobot.envs.utils import env_to_policy_features, preprocess_observation

    cfg = EnvConfig.get_choice_class("plato_block3d_flat")(task="rotate_pos", render_size=32)
    assert env_to_policy_features(cfg).keys() == {F.ACTION, F.OBS_STATE, F.OBS_ENV_STATE, F.OBS_GOAL}
    platforms = EnvConfig.get_choice_class("plato_block3d_platforms")(task="all", fixed_mass=True)
    assert platforms.gym_id == "plato/Block3D-Platforms-v0" and platforms.task_names() == list(
        Block3DPlatformsEnv.TASKS
    )
    assert platforms.gym_kwargs["fixed_mass"] and platforms.gym_kwargs["task"] == "push_forward"
    envs = make_env(cfg, n_envs=1)
    vec_env = envs["rotate_pos"][0]
    try:
        obs, _ = vec_env.reset(seed=[0])
        batch = preprocess_observation(obs)
        assert batch[F.OBS_STATE].shape == (1, 15) and batch[F.OBS_ENV_STATE].shape == (1, 15)
        assert batch[F.OBS_GOAL].shape == (1, 15) and batch[F.OBS_GOAL].dtype == torch.float32
        assert list(vec_env.call("task")) == ["rotate_pos"]
        state = batch[F.OBS_STATE].numpy()
        actions = np.concatenate([state[:, 0:6], state[:, 12:13]], axis=1).astype(np.float32)
        obs, _, terminated, truncated, info = vec_env.step(actions)
        assert not terminated.any() and not truncated.any() and F.INFO_IS_SUCCESS in info
    finally:
        vec_env.close()


def test_record_by_world_name(tmp_path):
    from plato_lerobot.scripts.plato_record import main

    main(
        [
            "--world",
            "block3d_flat",
            "--episodes",
            "1",
            "--root",
            str(tmp_path / "ds"),
            "--repo-id",
            "local/b3d",
            "--max-episode-steps",
            "60",
        ]
    )
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    dataset = LeRobotDataset("local/b3d", root=tmp_path / "ds")
    assert dataset.meta.total_episodes == 1 and 0 < dataset.meta.total_frames <= 60
    assert dataset.features[F.OBS_STATE]["shape"] == (15,) and dataset.features[F.ACTION]["shape"] == (7,)


def test_keyboard_play_3d_headless():
    import pygame

    from plato_lerobot.scripts.plato_teleop import main
    from plato_lerobot.worlds.panda.keyboard import KeyboardPlay3D

    env = Block3DFlatEnv(render_size=32)
    player = KeyboardPlay3D(env)
    obs, _ = env.reset(seed=0)
    player.reset(obs)
    for key in (pygame.K_RIGHT, pygame.K_w, pygame.K_g):
        pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=key))
    action = player.act(obs)
    agent = obs[F.ENV_AGENT_POS]
    assert action[0] > agent[0] and action[2] > agent[2] and action[1] == pytest.approx(agent[1]) and action[6] == 255
    for _ in range(3):
        obs, *_ = env.step(action)
        action = player.act(obs)
    assert obs[F.ENV_AGENT_POS][6] > 0.03 and obs[F.ENV_AGENT_POS][8] > 0.03  # moving +x and up
    pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_ESCAPE))
    assert player.act(obs) is None and player.quit
    player.close()
    env.close()
    main(["--world", "block3d_flat", "--max-steps", "2"])  # plato-teleop dispatches to the 3D player


def test_keyboard_recording_3d_headless(tmp_path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    plato_record.main(
        [
            "--world",
            "block3d_flat",
            "--source",
            "keyboard",
            "--episodes",
            "1",
            "--max-episode-steps",
            "3",
            "--root",
            str(tmp_path / "human"),
            "--repo-id",
            "local/human3d",
        ]
    )
    dataset = LeRobotDataset("local/human3d", root=tmp_path / "human")
    assert dataset.meta.total_frames == 3 and dataset.features[F.ACTION]["shape"] == (7,)

"""Mug3D-Platforms: the procedural mug, the handle-grasp primitives, goal demos, bad input, LeRobot and recording wiring.

Real physics throughout. The default suite makes goals for one drag, one lift and one rotate task
on one seed (a mug task reset is a few seconds on one core); every task on several seeds is
``@pytest.mark.slow``, and the 50-seed figures come from ``benchmarks/goal_demo_sweep.py``.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from test_block3d import assert_play_touches_with_every_kind

import plato_lerobot  # noqa: F401  (registers the gym ids and LeRobot env types)
from plato_lerobot import features as F
from plato_lerobot.worlds.mug3d_platforms import primitives as prims
from plato_lerobot.worlds.mug3d_platforms.env import TASKS, Mug3DPlatformsEnv
from plato_lerobot.worlds.panda import objects
from plato_lerobot.worlds.panda.geometry import euler_to_quat, quat_angle
from plato_lerobot.worlds.panda.scene import PLATFORM_TOP_Z, TABLE_TOP_Z

from rollouts import idle_succeeds, replay


def test_tasks_are_the_papers_columns_and_name_the_released_primitives():
    assert list(TASKS) == [
        "push_forward",
        "push_left",
        "push_backward",
        "push_right",
        "rotate_pos",
        "rotate_neg",
        "lift_forward",
        "lift_left",
        "lift_backward",
        "lift_right",
    ]
    assert TASKS["push_left"].primitive_names == ("pull_left",)  # the released handle drag
    assert {TASKS[t].criterion for t in TASKS if t.startswith("rotate")} == {"angle"}


@pytest.mark.parametrize("s", [0.05, 0.07, 0.09])
def test_handle_grasp_point_is_on_the_handle_and_the_fingers_clear_the_cup(s):
    """The released grasp point lies within the handle's top bar's reach, above its bottom face, outside the cup."""
    parts = objects.mug_parts(s)
    top_bar = parts[1 + objects.MUG_STAVES]
    _, (hx, hy, hz), (cx, cy, cz), _ = top_bar
    grasp = objects.mug_handle_grasp(np.zeros(3), 0.0, s)
    assert abs(grasp[0]) < 1e-12 and cy - hy < grasp[1] < cy + hy
    # the Franka finger pads reach 0.0113 m below the grasp point and 0.05 m above: they span the top bar
    assert grasp[2] - 0.0113 < cz - hz and grasp[2] + 0.05 > cz + hz
    # a finger (1.45 cm either side of the grasp point along the handle) stays outside the cup wall
    assert grasp[1] - 0.0145 > objects.MUG_RADIUS * s * np.cos(np.arcsin(hx / (objects.MUG_RADIUS * s)))
    # the grasp point turns with the mug: handle on local +y
    turned = objects.mug_handle_grasp(np.zeros(3), np.pi / 2, s)
    np.testing.assert_allclose(turned[:2], [-objects.MUG_GRASP_RADIUS * s, 0.0], atol=1e-12)


def test_yaw_range_is_the_papers_split():
    rng = np.random.default_rng(0)
    low, high = np.zeros(2), np.ones(2)
    subset = [objects.Mug("subset").draw_start(rng, low, high, False).yaw for _ in range(300)]
    full = [objects.Mug("full").draw_start(rng, low, high, False).yaw for _ in range(300)]
    assert max(np.abs(subset)) <= np.pi / 4 and max(np.abs(full)) > 3 * np.pi / 4
    start = objects.Mug().draw_start(rng, low, high, fixed_mass=True)
    assert start.mass == objects.RELEASED_MUG_MASS and start.size[0] == start.size[1] == start.size[2]
    with pytest.raises(ValueError, match="yaw_range"):
        Mug3DPlatformsEnv(yaw_range="half")


def test_check_env():
    from gymnasium.utils.env_checker import check_env

    check_env(Mug3DPlatformsEnv(render_mode=None), skip_render_check=True)


def test_free_play_start_layout_and_upright_mug():
    env = gym.make("plato/Mug3D-Platforms-v0", render_mode=None, yaw_range="subset")
    obs, info = env.reset(seed=2)
    state = obs[F.ENV_ENVIRONMENT_STATE]
    assert obs[F.ENV_AGENT_POS].shape == (15,) and state.shape == (15,) and np.all(obs[F.ENV_GOAL] == 0)
    assert 0.05 <= state[12] <= 0.09 and state[12] == state[13] == state[14]
    assert abs(state[2] - TABLE_TOP_Z) < 0.004 and np.all(np.abs(state[3:6]) < 0.01), "standing still on the table"
    assert objects.mug_is_upright(state[6:9]) and abs(state[8]) <= np.pi / 4 + 0.02
    low, high = env.unwrapped._start_box()
    assert np.all(state[:2] >= low - 0.005) and np.all(state[:2] <= high + 0.005)
    assert not info[F.INFO_CONTACT] and not info[F.INFO_IS_SUCCESS]
    scene = prims.Scene.from_obs(obs)
    kinds = {c.kind for c in prims.feasible_choices(scene)}
    assert prims.PULL in kinds and not scene.on_platform
    env.close()


def check_goal(task: str, start: np.ndarray, goal: np.ndarray) -> None:
    """The goal is what the task says: moved that way, turned that way, or standing on that platform."""
    assert objects.mug_is_upright(goal[6:9]), task
    move = goal[:3] - start[:3]
    turn = (goal[8] - start[8] + np.pi) % (2 * np.pi) - np.pi
    direction = np.array(
        {"forward": (0, 1), "left": (-1, 0), "backward": (0, -1), "right": (1, 0)}.get(task.split("_")[1], (0, 0))
    )
    if task.startswith("push"):
        assert np.dot(move[:2], direction) > 0.02 and abs(move[2]) < 0.005, (task, move)
    elif task.startswith("rotate"):
        assert np.degrees(turn) * (1 if task == "rotate_pos" else -1) > 15 and np.linalg.norm(move) < 0.02, (
            task,
            turn,
            move,
        )
    else:
        assert abs(goal[2] - PLATFORM_TOP_Z) < 0.004 and np.dot(move[:2], direction) > 0.025, (task, goal[:3])


def check_task(task: str, seeds, idle_seeds=()) -> None:
    env, idle_env = Mug3DPlatformsEnv(task=task, render_mode=None), Mug3DPlatformsEnv(task=task, render_mode=None)
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        assert env.max_steps == len(env.goal_demo) + env.EXTRA_EVAL_STEPS and env.goal_demo.shape[1] == 7
        check_goal(task, obs[F.ENV_ENVIRONMENT_STATE], env.goal)
        _, info = replay(env, env.goal_demo)
        assert info[F.INFO_IS_SUCCESS], (task, seed)
        if seed in idle_seeds:
            assert not idle_succeeds(idle_env, seed, env.goal), (task, seed)
    env.close()
    idle_env.close()


@pytest.mark.parametrize("task", ["push_left", "lift_forward"])  # a rotate goal: test_restore_is_bit_exact
def test_goal_demo_makes_the_goal_and_replays_to_success(task):
    check_task(task, seeds=[0], idle_seeds=[0] if task == "push_left" else [])


@pytest.mark.slow
@pytest.mark.parametrize("task", list(TASKS))
def test_every_task_goal_demo_on_several_seeds(task):
    check_task(task, seeds=range(4), idle_seeds=[0])


def test_restore_replays_to_the_goal_state():
    """A rotate goal replayed in full from the restored start ends at the goal state: bit for bit on the
    Intel Xeon machines the world was built on; on an AMD EPYC one (pybullet compiled there) the replay
    ended 0.15 mm and 0.0034 rad (yaw) away, so the check allows 1 mm and 0.01 rad."""
    env = Mug3DPlatformsEnv(task="rotate_neg", render_mode=None)
    start, _ = env.reset(seed=1)
    check_goal("rotate_neg", start[F.ENV_ENVIRONMENT_STATE], env.goal)
    successes = []
    for action in env.goal_demo:
        obs, _, _, _, info = env.step(action)  # past the first success, to the end of the demo
        successes.append(info[F.INFO_IS_SUCCESS])
    assert any(successes) and not successes[0]
    np.testing.assert_allclose(obs[F.ENV_ENVIRONMENT_STATE][0:3], env.goal[0:3], atol=1e-3)
    assert quat_angle(euler_to_quat(env.goal[6:9]), euler_to_quat(obs[F.ENV_ENVIRONMENT_STATE][6:9])) < 0.01
    env.close()


def test_bad_input_gets_clear_errors_and_blowups_truncate():
    with pytest.raises(ValueError, match="Unknown Mug3DPlatformsEnv task 'tip'.*push_left"):
        Mug3DPlatformsEnv(task="tip")
    env = Mug3DPlatformsEnv(render_mode=None)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(7, np.float32))
    obs, _ = env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(7,\)"):
        env.step(np.zeros(6, np.float32))
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.array([0.4, 0.1, 0.5, np.pi, 0, np.nan, 0], np.float32))
    env.bullet.resetBasePositionAndOrientation(env.mug, [0.4, 0.9, 0.1], [0, 0, 0, 1])  # off the table
    obs, _, terminated, truncated, info = env.step(env.unwrapped.still_action())
    assert truncated and not terminated and info[F.INFO_BLOWUP] and all(np.all(np.isfinite(v)) for v in obs.values())
    env.close()


def test_feasibility_follows_the_released_rules():
    """Nothing when the mug is down, or on a platform but not over its strip; only the lift back down from a platform."""
    agent = np.zeros(15, np.float32)
    agent[3], agent[5] = np.pi, -np.pi / 2

    def scene(pos, euler=(0, 0, 0), s=0.07):
        return prims.Scene.from_obs(
            {
                F.ENV_AGENT_POS: agent,
                F.ENV_ENVIRONMENT_STATE: np.array([*pos, 0, 0, 0, *euler, 0, 0, 0, s, s, s], np.float32),
            }
        )

    middle = scene((0.42, 0.13, TABLE_TOP_Z))
    kinds = {c.kind for c in prims.feasible_choices(middle)}
    assert kinds == {prims.PULL, prims.ROTATE, prims.LIFT}
    assert prims.feasible_choices(scene((0.42, 0.13, TABLE_TOP_Z), euler=(np.pi / 2, 0, 0))) == []  # fallen over
    high_y = 0.1278 + 0.4556 / 2 - 0.01 - 0.04  # on the forward platform's centre-line
    on_platform = prims.feasible_choices(scene((0.42, high_y, PLATFORM_TOP_Z)))
    assert [c.name for c in on_platform] == ["lift_backward"]
    assert prims.feasible_choices(scene((0.42, 0.13, PLATFORM_TOP_Z))) == []  # up in the air, off any platform strip
    # a handle pointing straight at the wall leaves no room on that platform for a big mug
    toward_forward_wall = scene((0.42, 0.13, TABLE_TOP_Z), euler=(0, 0, 0), s=0.09)  # handle on +y (forward)
    assert "lift_forward" not in {c.name for c in prims.feasible_choices(toward_forward_wall)}
    assert "lift_backward" in {c.name for c in prims.feasible_choices(toward_forward_wall)}


def test_lerobot_env_type_takes_one_task_a_list_or_all():
    from lerobot.envs.configs import EnvConfig

    cls = EnvConfig.get_choice_class("plato_mug3d_platforms")
    assert cls(task="all").task_names() == list(TASKS)
    assert cls(task="lift_left, rotate_neg").task_names() == ["lift_left", "rotate_neg"]
    with pytest.raises(ValueError, match="Unknown task.*tip"):
        cls(task="push_left,tip").task_names()
    config = cls(task="rotate_pos", yaw_range="subset", fixed_mass=True)
    assert config.gym_id == "plato/Mug3D-Platforms-v0"
    assert config.gym_kwargs["yaw_range"] == "subset" and config.gym_kwargs["fixed_mass"]
    assert {key: f.shape for key, f in config.features.items()} == {
        "action": (7,),
        "agent_pos": (15,),
        "environment_state": (15,),
        "goal": (15,),
    }


def test_record_and_keyboard_by_world_name(tmp_path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from plato_lerobot.scripts.plato_record import main

    main(
        [
            "--world",
            "mug3d_platforms",
            "--episodes",
            "1",
            "--root",
            str(tmp_path / "ds"),
            "--repo-id",
            "local/mug",
            "--max-episode-steps",
            "15",
            "--yaw-range",
            "subset",
        ]
    )
    dataset = LeRobotDataset("local/mug", root=tmp_path / "ds")
    assert dataset.meta.total_episodes == 1 and 0 < dataset.meta.total_frames <= 15
    assert dataset.meta.robot_type == "mug3d_platforms" and dataset.features[F.OBS_ENV_STATE]["shape"] == (15,)
    card = (tmp_path / "ds" / "README.md").read_text()
    assert "Mug3D-Platforms play data" in card and "**yaw_range:** subset" in card
    with pytest.raises(SystemExit):
        main(
            [
                "--world",
                "block3d_flat",
                "--episodes",
                "1",
                "--root",
                str(tmp_path / "x"),
                "--repo-id",
                "local/x",
                "--yaw-range",
                "subset",
            ]
        )

    from plato_lerobot.scripts.plato_teleop import main as teleop

    teleop(["--world", "mug3d_platforms", "--max-steps", "2"])  # the 3D keyboard player


def test_scripted_play_draws_the_released_kind_weights():
    rng = np.random.default_rng(0)
    agent = np.zeros(15, np.float32)
    state = np.array([0.42, 0.13, TABLE_TOP_Z, 0, 0, 0, 0, 0, 0.3, 0, 0, 0, 0.06, 0.06, 0.06], np.float32)
    scene = prims.Scene.from_obs({F.ENV_AGENT_POS: agent, F.ENV_ENVIRONMENT_STATE: state})
    choices = prims.feasible_choices(scene)
    kinds = [prims.draw_choice(scene, choices, rng).kind for _ in range(3000)]
    shares = {kind: kinds.count(kind) / len(kinds) for kind in prims.KINDS}
    for kind, weight in prims.KIND_WEIGHTS.items():
        assert abs(shares[kind] - weight / 4.5) < 0.03, shares


@pytest.mark.slow
def test_scripted_play_interacts_with_every_primitive_kind():
    assert_play_touches_with_every_kind("mug3d_platforms", prims.KINDS, seeds=12)

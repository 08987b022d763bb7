"""Block2D: gymnasium conformance, physics rules, tasks and goal generation, LeRobot wiring."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import plato_lerobot  # noqa: F401  (registers plato/Block2D-v0 and plato_block2d)
from plato_lerobot import features as F
from plato_lerobot.play.demonstrator import ScriptedPlay
from plato_lerobot.worlds.block2d import env as block2d
from plato_lerobot.worlds.block2d.env import TASKS, Block2DEnv, StartState

from rollouts import idle_succeeds


@pytest.mark.parametrize("task", [None, "tip"])
def test_check_env(task):
    check_env(Block2DEnv(task=task), skip_render_check=False)


def test_gym_make_and_observation_layout():
    env = gym.make("plato/Block2D-v0", task="push_left")
    obs, info = env.reset(seed=3)
    assert obs[F.ENV_AGENT_POS].shape == (5,) and obs[F.ENV_AGENT_POS].dtype == np.float32
    assert obs[F.ENV_ENVIRONMENT_STATE].shape == (8,) and obs[F.ENV_GOAL].shape == (8,)
    assert np.all(obs[F.ENV_GOAL][6:8] == obs[F.ENV_ENVIRONMENT_STATE][6:8])  # same block, same size
    assert set(info) >= {F.INFO_CONTACT, F.INFO_IS_SUCCESS}
    free_obs, _ = gym.make("plato/Block2D-v0").reset(seed=3)
    assert np.all(free_obs[F.ENV_GOAL] == 0)


@pytest.mark.parametrize("task", sorted(TASKS))
def test_goal_demo_replay_succeeds_and_doing_nothing_fails(task):
    """Replaying the goal's waypoints from the restored start must reach the goal (>= 99/100)."""
    env, idle_env = Block2DEnv(task=task), Block2DEnv(task=task)
    replay_successes, idle_successes = 0, 0
    for seed in range(100):
        env.reset(seed=seed)
        demo = env.unwrapped.goal_demo
        assert demo.ndim == 2 and demo.shape[1] == 3 and len(demo) > 0
        assert env.max_steps == len(demo) + block2d.EXTRA_EVAL_STEPS
        for action in demo:
            _, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                break
        replay_successes += bool(info[F.INFO_IS_SUCCESS])
        if seed < 15:  # doing nothing, from the very same start and goal
            idle_successes += idle_succeeds(idle_env, seed, env.goal)
    assert replay_successes >= 99
    assert idle_successes == 0


def test_task_starts_wait_for_action():
    """A task start never has the ego touching the block: push_left seed 1019 once started so, and the
    block crept to its goal under the resting ego in 33 steps of doing nothing. Free play keeps such starts."""
    free, task_env = Block2DEnv(), Block2DEnv(task="push_left")
    free.reset(seed=1019)
    assert free.in_contact()  # the released start, kept for play
    task_env.reset(seed=1019)
    assert not task_env.in_contact() and task_env._at_rest()
    assert not idle_succeeds(Block2DEnv(task="push_left"), 1019, task_env.goal)
    touching = 0
    for seed in range(100_000, 100_060):
        free.reset(seed=seed)
        touching += free.in_contact()
        task_env.reset(seed=seed)
        assert not task_env.in_contact() and task_env._at_rest(), seed
    assert touching >= 1  # play's draw on these seeds did touch


def test_success_criteria_thresholds():
    goal = np.array([100, 50, 0, 0, 0.5, 0, 40, 60], np.float32)
    near, far = goal.copy(), goal.copy()
    near[0] += 14.0
    far[0] += 16.0
    assert block2d.is_success(TASKS["push_left"], near, goal)
    assert not block2d.is_success(TASKS["push_left"], far, goal)
    turned = goal.copy()
    turned[4] += np.deg2rad(14.0)
    assert block2d.is_success(TASKS["tip"], turned, goal)
    turned[4] += np.deg2rad(2.0)
    assert not block2d.is_success(TASKS["tip"], turned, goal)
    wrapped = goal.copy()
    wrapped[4] = goal[4] + 2 * np.pi  # same orientation, one turn later
    assert block2d.is_success(TASKS["side_rotate"], wrapped, goal)


def test_tether_attaches_only_within_reach_and_breaks_on_release():
    env = Block2DEnv()
    env.reset(seed=0)
    size = (40.0, 40.0)
    reach = block2d.TETHER_REACH * max(block2d.EGO_SIZE, *size)
    # Out of reach: grabbing does nothing.
    env._build_world(StartState((100.0 + reach + 10, 20.0), (100.0, 20.0), size, 10.0))
    obs, _, _, _, info = env.step(np.array([*env.ego.position, 1.0], np.float32))
    assert obs[F.ENV_AGENT_POS][4] == 0 and env.tether is None and not info[F.INFO_CONTACT]
    # Within reach: the rope ties, counts as contact, and holds while pulling away.
    env._build_world(StartState((100.0 + reach - 10, 20.0), (100.0, 20.0), size, 10.0))
    obs, _, _, _, info = env.step(np.array([*env.ego.position, 1.0], np.float32))
    assert obs[F.ENV_AGENT_POS][4] == 1 and info[F.INFO_CONTACT]
    start_x = obs[F.ENV_ENVIRONMENT_STATE][0]
    for _ in range(10):
        obs, *_ = env.step(np.array([obs[F.ENV_AGENT_POS][0] + 60, 20.0, 1.0], np.float32))
    assert obs[F.ENV_ENVIRONMENT_STATE][0] > start_x + 20, "the tether should drag the block"
    # Release: the rope is gone at once, and moving away leaves the block behind.
    obs, _, _, _, info = env.step(np.array([*obs[F.ENV_AGENT_POS][0:2], 0.0], np.float32))
    assert obs[F.ENV_AGENT_POS][4] == 0 and env.tether is None
    for _ in range(5):
        obs, _, _, _, info = env.step(obs[F.ENV_AGENT_POS][0:3] + np.array([0.0, 60.0, 0.0], np.float32))
    assert env.tether is None and not info[F.INFO_CONTACT]


def test_contact_when_touching():
    env = Block2DEnv()
    env.reset(seed=0)
    env._build_world(StartState((150.0, 20.0), (100.0, 20.0), (40.0, 40.0), 10.0))
    obs = env._get_obs()
    for _ in range(10):  # walk right into the block's side
        obs, _, _, _, info = env.step(np.array([obs[F.ENV_AGENT_POS][0] - 20, 20.0, 0.0], np.float32))
        if info[F.INFO_CONTACT]:
            break
    assert info[F.INFO_CONTACT] and env.tether is None


class ScriptedStarts(Block2DEnv):
    """Block2D whose start sampler replays a given list (to exercise the rejection rule)."""

    def __init__(self, starts):
        super().__init__()
        self.starts = list(starts)

    def _draw_start(self):
        return self.starts.pop(0)


def test_reset_rejects_escaped_and_tilted_starts():
    good = StartState((70.0, 90.0), (220.0, 40.0), (40.0, 60.0), 10.0)
    outside = StartState((70.0, 90.0), (460.0, 40.0), (40.0, 60.0), 10.0)
    # A tall block balanced half over the right ledge's edge falls off and ends up tilted.
    tilted = StartState((70.0, 90.0), (295.0, 195.0), (30.0, 80.0), 10.0)
    env = ScriptedStarts([outside, tilted, good])
    env._build_world(tilted)
    assert abs(env.block.angle) > block2d.MAX_START_ANGLE, "test premise: this start tilts"
    env.reset(seed=0)
    assert env.starts == []  # the first two were drawn and rejected
    assert abs(env.object_state()[0] - 220.0) < 1.0


def test_random_starts_are_settled_and_upright():
    env = Block2DEnv()
    sizes, masses = [], []
    for seed in range(30):
        obs, _ = env.reset(seed=seed)
        state = obs[F.ENV_ENVIRONMENT_STATE]
        assert abs(state[4]) <= block2d.MAX_START_ANGLE
        assert np.all(np.abs(state[2:4]) < 1.0), "the block should be at rest after settling"
        sizes.append(state[6:8])
        masses.append(env.block.mass)
    sizes = np.array(sizes)
    assert sizes.min(axis=0).tolist() >= [30, 30] and sizes.max(axis=0).tolist() <= [60, 80]
    assert len(set(np.round(masses, 3))) > 20 and min(masses) >= 5 and max(masses) <= 15
    fixed = Block2DEnv(fixed_mass=True)
    fixed.reset(seed=0)
    assert fixed.block.mass == block2d.RELEASED_BLOCK_MASS


def test_seeding_is_reproducible():
    a, b = Block2DEnv(task="lift"), Block2DEnv(task="lift")
    obs_a, _ = a.reset(seed=11)
    obs_b, _ = b.reset(seed=11)
    for key in obs_a:
        np.testing.assert_array_equal(obs_a[key], obs_b[key])
    np.testing.assert_array_equal(a.goal_demo, b.goal_demo)


def test_demonstrator_produces_interactions_of_every_primitive():
    env, play = Block2DEnv(), ScriptedPlay("block2d", np.random.default_rng(0))
    contact_frames_by_kind = dict.fromkeys(("push", "pull", "tip", "side_rotate"), 0)
    names = set()
    for seed in range(50):
        obs, _ = env.reset(seed=seed)
        play.reset(obs)
        while (action := play.act(obs)) is not None:
            kind = play.primitive.choice.kind
            names.add(play.task)
            obs, _, _, truncated, info = env.step(action)
            contact_frames_by_kind[kind] += info[F.INFO_CONTACT]
            if truncated:
                break
    assert all(count > 0 for count in contact_frames_by_kind.values()), contact_frames_by_kind
    assert {"push_left", "push_right", "pull_left", "pull_right", "lift", "tip"} <= names
    assert names & {"left_side_rotate", "right_side_rotate"}


def play_actions(labels: str, episodes: int = 10) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(agent states, actions, same-primitive mask of consecutive frames) of scripted play."""
    env, states, actions, same = Block2DEnv(), [], [], []
    for seed in range(episodes):
        play = ScriptedPlay("block2d", np.random.default_rng(seed), action_labels=labels)
        obs, _ = env.reset(seed=seed)
        play.reset(obs)
        previous = None
        while (action := play.act(obs)) is not None:
            same.append(previous is play.primitive)
            previous = play.primitive
            states.append(obs[F.ENV_AGENT_POS])
            actions.append(action)
            obs, *_ = env.step(action)
    return np.array(states), np.array(actions), np.array(same)


def test_phase_labels_hold_each_stage_target_and_carrots_follow_the_velocity():
    """Phase targets change only between stages; carrots change almost every frame.

    Carrots are the ego's own velocity in disguise (``pos + v / KP``), which is why they are
    only an ablation: a policy can predict them by copying its input.
    """
    for labels, low, high in (("phase", 0.0, 0.35), ("carrot", 0.7, 1.0)):
        states, actions, same = play_actions(labels)
        changed = np.any(np.abs(np.diff(actions[:, :2], axis=0)) > 1e-3, axis=1)[same[1:]]
        assert low <= changed.mean() <= high, (labels, changed.mean())
    # A phase target is where the stage should end, not one step ahead: most are > 5 px away.
    states, actions, _ = play_actions("phase")
    assert np.median(np.linalg.norm(actions[:, :2] - states[:, :2], axis=1)) > 5.0


def test_unknown_action_labels_are_refused():
    with pytest.raises(ValueError, match="phase"):
        play_actions("velocity", episodes=1)
    with pytest.raises(ValueError, match="Block2D option"):
        ScriptedPlay("block3d_flat", np.random.default_rng(0), action_labels="carrot")


def test_velocity_control_moves_at_the_commanded_speed():
    env = Block2DEnv(control="velocity")
    obs, _ = env.reset(seed=1)
    x0 = obs[F.ENV_AGENT_POS][0]
    direction = 1.0 if x0 < 200 else -1.0
    obs, *_ = env.step(np.array([direction * 100.0, 0.0, 0.0], np.float32))
    assert obs[F.ENV_AGENT_POS][0] - x0 == pytest.approx(direction * 100.0 * block2d.DT, abs=1e-3)
    assert obs[F.ENV_AGENT_POS][2] == pytest.approx(direction * 100.0, abs=1e-3)


def test_waypoint_control_is_the_speed_capped_p_law():
    env = Block2DEnv()
    obs, _ = env.reset(seed=1)
    x, y = obs[F.ENV_AGENT_POS][0:2]
    obs, *_ = env.step(np.array([x + 20.0, y + 100.0, 0.0], np.float32))
    # vx = 1.5 * 20 = 30 px/s; vy = 5 * 100 = 500 -> capped at 150 px/s.
    assert obs[F.ENV_AGENT_POS][2:4] == pytest.approx([30.0, 150.0], abs=1e-3)


def test_bad_input_gets_clear_errors():
    with pytest.raises(ValueError, match="Unknown Block2D task 'push_up'.*push_left"):
        Block2DEnv(task="push_up")
    env = Block2DEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        env.step(np.zeros(2, np.float32))
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.array([np.nan, 0, 0], np.float32))
    with pytest.raises(RuntimeError, match="reset"):
        Block2DEnv().step(np.zeros(3, np.float32))


def test_physics_blowup_truncates_cleanly():
    env = Block2DEnv(task="push_left")
    obs, _ = env.reset(seed=0)
    env.block.position = (5_000.0, 5_000.0)  # a body escaped the box
    obs, _, terminated, truncated, info = env.step(env.unwrapped.still_action())
    assert truncated and not terminated and info[F.INFO_BLOWUP] and not info[F.INFO_IS_SUCCESS]
    assert all(np.all(np.isfinite(v)) for v in obs.values())
    env.block.velocity = (np.nan, 0.0)
    obs, _, _, truncated, info = env.step(env.unwrapped.still_action())
    assert truncated and info[F.INFO_BLOWUP] and all(np.all(np.isfinite(v)) for v in obs.values())


def test_render_rgb_array():
    env = Block2DEnv(task="tip", render_size=128)
    env.reset(seed=0)
    image = env.render()
    assert image.shape == (128, 128, 3) and image.dtype == np.uint8
    assert len(np.unique(image.reshape(-1, 3), axis=0)) > 3  # background, ledges, block, ego, goal


def test_lerobot_env_factory_and_one_rollout_step():
    import torch
    from lerobot.envs.configs import EnvConfig
    from lerobot.envs.factory import make_env
    from lerobot.envs.utils import env_to_policy_features, preprocess_observation

    cfg = EnvConfig.get_choice_class("plato_block2d")(task="pull_left")
    assert env_to_policy_features(cfg).keys() == {F.ACTION, F.OBS_STATE, F.OBS_ENV_STATE, F.OBS_GOAL}
    envs = make_env(cfg, n_envs=2)
    vec_env = envs["pull_left"][0]
    try:
        obs, _ = vec_env.reset(seed=[0, 1])
        batch = preprocess_observation(obs)
        assert batch[F.OBS_STATE].shape == (2, 5) and batch[F.OBS_ENV_STATE].shape == (2, 8)
        assert batch[F.OBS_GOAL].shape == (2, 8) and batch[F.OBS_GOAL].dtype == torch.float32
        assert list(vec_env.call("task")) == ["pull_left", "pull_left"]
        actions = np.concatenate([batch[F.OBS_STATE][:, 0:2].numpy(), np.zeros((2, 1))], axis=1)
        obs, _, terminated, truncated, info = vec_env.step(actions.astype(np.float32))
        assert not terminated.any() and not truncated.any()
        assert F.INFO_IS_SUCCESS in info
    finally:
        vec_env.close()


def test_keyboard_play_headless():
    import pygame

    from plato_lerobot.scripts.plato_teleop import main
    from plato_lerobot.worlds.block2d.keyboard import KeyboardPlay

    env = Block2DEnv()
    player = KeyboardPlay(env)
    obs, _ = env.reset(seed=0)
    player.reset(obs)
    for key in (pygame.K_RIGHT, pygame.K_g):
        pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=key))
    action = player.act(obs)
    assert (
        action[0] > obs[F.ENV_AGENT_POS][0] and action[1] == pytest.approx(obs[F.ENV_AGENT_POS][1]) and action[2] == 1
    )
    obs, *_ = env.step(action)
    assert obs[F.ENV_AGENT_POS][2] == pytest.approx(60.0, abs=1e-3)  # half-way to 120 px/s (50/50 smoothing)
    pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_ESCAPE))
    assert player.act(obs) is None and player.quit
    player.close()
    main(["--world", "block2d", "--max-steps", "3"])


def test_lerobot_env_type_takes_several_tasks_or_all():
    from lerobot.envs.configs import EnvConfig

    config_class = EnvConfig.get_choice_class("plato_block2d")
    assert config_class(task="all").task_names() == list(TASKS)
    envs = config_class(task="tip,lift").create_envs(n_envs=1)
    assert list(envs) == ["tip", "lift"]
    assert list(envs["tip"][0].call("task")) == ["tip"]
    for group in envs.values():
        group[0].close()
    with pytest.raises(ValueError, match="Unknown task.*push_up"):
        config_class(task="push_up").task_names()

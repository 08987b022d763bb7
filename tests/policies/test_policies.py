"""PLATO, Play-LMP and Play-GCBC as LeRobot policies: unit behaviour, then lerobot-train end to end.

The end-to-end tests record a tiny Block2D play dataset with ``plato-record``'s module, segment
it with ``plato-segment``'s, and run LeRobot's own CLIs in subprocesses (plugin discovery).
Subprocesses get ``OMP_NUM_THREADS=1``: on a loaded 2-core machine torch's thread pool is
ten times slower than one thread.
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from lerobot.configs import FeatureType, PolicyFeature, PreTrainedConfig
from lerobot.datasets import LeRobotDatasetMetadata
from lerobot.policies.factory import get_policy_class, make_policy, make_pre_post_processors

import lerobot_policy_plato  # noqa: F401  (registers the policy types, as LeRobot's CLIs do)
from plato_lerobot.features import ACTION, OBS_ENV_STATE, OBS_GOAL, OBS_STATE
from plato_lerobot.policies.common.networks import L1Waypoint, WaypointMixture
from plato_lerobot.policies.common.sampler import NotSegmentedError

from helpers import BIN, run

TYPES = ("plato", "play_lmp", "play_gcbc")


def make_config(policy_type: str, state: int = 5, objects: int = 8, goal: int = 8, **kwargs) -> PreTrainedConfig:
    config = PreTrainedConfig.get_choice_class(policy_type)(device="cpu", push_to_hub=False, **kwargs)
    config.input_features = {
        OBS_STATE: PolicyFeature(FeatureType.STATE, (state,)),
        OBS_ENV_STATE: PolicyFeature(FeatureType.ENV, (objects,)),
        OBS_GOAL: PolicyFeature(FeatureType.STATE, (goal,)),
    }
    config.output_features = {ACTION: PolicyFeature(FeatureType.ACTION, (3,))}
    return config


def observation(batch: int = 2, seed: int = 0) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    return {
        OBS_STATE: torch.randn(batch, 5, generator=g),
        OBS_ENV_STATE: torch.randn(batch, 8, generator=g),
        OBS_GOAL: torch.randn(batch, 8, generator=g),
    }


@pytest.fixture(scope="session")
def play(block2d_play) -> dict[str, Path]:
    """A recorded raw Block2D play dataset and its segmented copy (conftest.py)."""
    return block2d_play


def metadata(play, which: str = "segmented") -> LeRobotDatasetMetadata:
    return LeRobotDatasetMetadata(f"local/{which}", root=play[which])


# --- registration and test-time behaviour (no dataset) ----------------------------------


@pytest.mark.parametrize("policy_type", TYPES + ("plato_pre", "plato_r"))
def test_types_are_registered_with_their_classes(policy_type):
    cls = get_policy_class(policy_type)
    assert cls.name == policy_type and cls.config_class is type(PreTrainedConfig.get_choice_class(policy_type)())


def test_ablation_types_only_change_defaults():
    pre, r = make_config("plato_pre"), make_config("plato_r")
    assert pre.posterior_encodes_pre and not pre.prior_sees_robot
    assert r.prior_sees_robot and not r.posterior_encodes_pre
    assert make_config("plato").soft_boundary == 10 and make_config("plato", horizon=40).soft_boundary == 20


def test_plugin_import_is_light():
    code = "import sys, lerobot_policy_plato; print(any(m.endswith('modeling_plato') or m.endswith('.policy') for m in sys.modules if m.startswith('plato_lerobot')))"
    assert run([sys.executable, "-c", code]).strip().endswith("False")


@pytest.mark.parametrize("policy_type", TYPES)
def test_select_action_shape_and_chunk(policy_type):
    policy = get_policy_class(policy_type)(make_config(policy_type))
    assert policy.select_action(observation()).shape == (2, 3)
    assert policy.predict_action_chunk(observation()).shape == (2, 1, 3)


def trace_plans_and_gru_zeroing(policy) -> tuple[list[int], list[bool]]:
    """Hooks on the policy: the step at which each plan is made, and whether each GRU call starts from zero."""
    plans, hidden_cleared = [], []
    prior = policy.prior.forward
    policy.prior.forward = lambda x: plans.append(len(hidden_cleared)) or prior(x)
    gru = policy.policy.forward
    policy.policy.forward = lambda x, h=None: hidden_cleared.append(h is None) or gru(x, h)
    return plans, hidden_cleared


def test_replans_every_replan_horizon_and_resets_the_gru():
    policy = get_policy_class("plato")(make_config("plato", replan_horizon=5))
    plans, hidden_cleared = trace_plans_and_gru_zeroing(policy)
    obs = observation()
    first = torch.stack([policy.select_action(obs) for _ in range(12)])
    assert plans == [0, 5, 10]
    assert hidden_cleared == [t % 5 == 0 for t in range(12)]
    policy.reset()
    again = torch.stack([policy.select_action(obs) for _ in range(12)])
    torch.testing.assert_close(first, again)
    assert plans == [0, 5, 10, 12, 17, 22]


@pytest.mark.parametrize("flush_horizon", [1, 8, 1000])
def test_flush_horizon_zeroes_the_gru_on_its_own_cadence(flush_horizon):
    """The plan still follows ``replan_horizon``; only the GRU state's zeroing moves."""
    policy = get_policy_class("plato")(make_config("plato", replan_horizon=5, flush_horizon=flush_horizon))
    plans, hidden_cleared = trace_plans_and_gru_zeroing(policy)
    obs = observation()
    for _ in range(12):
        policy.select_action(obs)
    assert plans == [0, 5, 10]
    assert hidden_cleared == [t % flush_horizon == 0 for t in range(12)]
    with pytest.raises(ValueError, match="flush_horizon must be >= 1"):
        make_config("plato", flush_horizon=0)


def test_goal_is_fixed_for_the_episode_and_may_be_unbatched():
    policy = get_policy_class("play_lmp")(make_config("play_lmp"))
    obs = observation(batch=3)
    reference = [policy.select_action(obs) for _ in range(3)]
    policy.reset()
    changed = [policy.select_action({**obs, OBS_GOAL: obs[OBS_GOAL] + t}) for t in range(3)]
    torch.testing.assert_close(torch.stack(reference), torch.stack(changed))
    policy.reset()
    single = {OBS_STATE: obs[OBS_STATE][:1], OBS_ENV_STATE: obs[OBS_ENV_STATE][:1], OBS_GOAL: obs[OBS_GOAL][0]}
    torch.testing.assert_close(policy.select_action(single), reference[0][:1])


def test_a_world_with_another_goal_layout_is_refused():
    policy = get_policy_class("plato")(make_config("plato"))
    obs = observation()
    with pytest.raises(ValueError, match="layout differs"):
        policy.select_action({**obs, OBS_GOAL: torch.zeros(2, 15), OBS_ENV_STATE: torch.zeros(2, 15)})


def test_goal_and_object_state_shapes_must_agree():
    with pytest.raises(ValueError, match="feature shapes mismatch"):
        get_policy_class("plato")(make_config("plato", goal=6))


def test_fixed_plan_replaces_the_prior_until_reset():
    policy = get_policy_class("plato")(make_config("plato"))
    obs = observation()
    with_prior = policy.select_action(obs)
    policy.reset()
    policy.fix_plan(torch.full((2, policy.latent_dim), 3.0))
    fixed = policy.select_action(obs)
    assert not torch.allclose(fixed, with_prior)
    torch.testing.assert_close(policy._plan, torch.full((2, policy.latent_dim), 3.0))
    policy.reset()
    torch.testing.assert_close(policy.select_action(obs), with_prior)


MASKED_VELOCITY = ["observation.state.vx", "observation.state.vy"]
NAMES = {"robot_names": ["x", "y", "vx", "vy", "grab"], "object_names": ["x", "y", "vx", "vy", "a", "w", "h", "m"]}


@pytest.mark.parametrize("policy_type", ["plato", "play_gcbc"])  # Play-LMP's prior sees the whole state
def test_masked_policy_inputs_are_invisible_to_the_policy(policy_type):
    """With the ego velocity masked, changing it cannot change an action; other inputs still do."""
    policy = get_policy_class(policy_type)(make_config(policy_type, masked_policy_inputs=MASKED_VELOCITY, **NAMES))
    obs = observation()
    reference = policy.select_action(obs)
    policy.reset()
    moved = obs[OBS_STATE].clone()
    moved[:, 2:4] += 5.0
    torch.testing.assert_close(policy.select_action({**obs, OBS_STATE: moved}), reference)
    policy.reset()
    moved[:, 0] += 5.0
    assert not torch.allclose(policy.select_action({**obs, OBS_STATE: moved}), reference)


def test_masked_input_dropout_shows_the_inputs_at_test_time():
    config = make_config("play_gcbc", masked_policy_inputs=MASKED_VELOCITY, masked_input_dropout=0.5, **NAMES)
    policy = get_policy_class("play_gcbc")(config)
    obs = observation()
    reference = policy.select_action(obs)
    policy.reset()
    moved = obs[OBS_STATE].clone()
    moved[:, 2:4] += 5.0
    assert not torch.allclose(policy.select_action({**obs, OBS_STATE: moved}), reference)
    states = torch.cat([obs[OBS_STATE], obs[OBS_ENV_STATE]], dim=-1)[:, None].expand(-1, 400, -1)
    dropped = policy.masked_states(
        obs[OBS_STATE][:, None].expand(-1, 400, -1),
        obs[OBS_ENV_STATE][:, None].expand(-1, 400, -1),
        np.random.default_rng(0),
    )
    hidden = (dropped[..., 2] == 0) & (dropped[..., 3] == 0)
    assert 0.4 < hidden.float().mean() < 0.6  # about half of the training frames
    torch.testing.assert_close(dropped[..., [0, 1, 4]], states[..., [0, 1, 4]])


def test_unknown_masked_input_names_the_known_ones():
    with pytest.raises(ValueError, match="vx"):
        get_policy_class("plato")(make_config("plato", masked_policy_inputs=["observation.state.speed"], **NAMES))


# --- with the recorded + segmented dataset ------------------------------------------------


def test_unsegmented_dataset_is_refused_with_the_command_to_run(play):
    with pytest.raises(NotSegmentedError, match="plato-segment"):
        make_policy(PreTrainedConfig.get_choice_class("plato")(device="cpu"), ds_meta=metadata(play, "raw"))


def test_dataset_and_policy_shapes_must_agree(play):
    config = make_config("plato", state=6)
    with pytest.raises(ValueError, match="feature shapes mismatch"):
        get_policy_class("plato")(config, dataset_meta=metadata(play))


@pytest.mark.parametrize("goal_statistics", ["object_state", "goal"])
def test_training_normalises_like_the_preprocessor(play, goal_statistics):
    """Training goals and the saved preprocessor's goals use the same statistics: the object state's
    by default (as the released code), ``observation.goal``'s with ``goal_statistics="goal"``."""
    meta = metadata(play)
    config = PreTrainedConfig.get_choice_class("plato")(device="cpu", goal_statistics=goal_statistics)
    policy = make_policy(config, ds_meta=meta)
    stats = meta.stats[OBS_GOAL if goal_statistics == "goal" else OBS_ENV_STATE]
    raw = policy.frames.tensors[OBS_ENV_STATE] * torch.as_tensor(meta.stats[OBS_ENV_STATE]["std"] + 1e-8).float()
    raw = raw + torch.as_tensor(meta.stats[OBS_ENV_STATE]["mean"]).float()
    expected = (raw - torch.as_tensor(stats["mean"]).float()) / (torch.as_tensor(stats["std"]).float() + 1e-8)
    torch.testing.assert_close(policy.frames.tensors[OBS_GOAL], expected, atol=1e-4, rtol=1e-4)
    preprocessor, _ = make_pre_post_processors(config, dataset_stats=meta.stats)
    frame = {OBS_STATE: torch.zeros(1, config.robot_dim), OBS_ENV_STATE: raw[:1], OBS_GOAL: raw[:1]}
    processed = preprocessor(frame)
    torch.testing.assert_close(processed[OBS_GOAL], expected[:1], atol=1e-4, rtol=1e-4)
    assert (goal_statistics == "object_state") == torch.allclose(processed[OBS_GOAL], processed[OBS_ENV_STATE])


def test_input_clip_bounds_training_and_evaluation_inputs_alike(play):
    """``input_clip`` clamps the normalised inputs in the training frames and in select_action, so an
    outlier (a box knocked over in 3D play) reaches the networks as a bounded value."""
    meta = metadata(play)
    plain = make_policy(PreTrainedConfig.get_choice_class("plato")(device="cpu"), ds_meta=meta)
    assert plain.frames.tensors[OBS_ENV_STATE].abs().max() > 1.0  # the play has entries beyond 1 std
    torch.manual_seed(0)
    clipped = make_policy(PreTrainedConfig.get_choice_class("plato")(device="cpu", input_clip=1.0), ds_meta=meta)
    for key in (OBS_STATE, OBS_ENV_STATE, OBS_GOAL):
        assert clipped.frames.tensors[key].abs().max() <= 1.0, key
    clipped.eval()
    at_bound = {key: value.clamp(-1.0, 1.0) for key, value in observation(batch=1).items()}
    at_bound[OBS_ENV_STATE][0, 0] = 1.0
    outlier = {**at_bound, OBS_ENV_STATE: at_bound[OBS_ENV_STATE].clone()}
    outlier[OBS_ENV_STATE][0, 0] = 160.0
    actions = []
    for obs in (outlier, at_bound):
        clipped.reset()
        actions.append(clipped.select_action(obs))
    torch.testing.assert_close(actions[0], actions[1])
    plain.eval()  # without the clip the outlier changes the action: the comparison above can fail
    far = plain.select_action(outlier)
    plain.reset()
    assert not torch.allclose(far, plain.select_action(at_bound))
    with pytest.raises(ValueError, match="input_clip must be >= 0"):
        PreTrainedConfig.get_choice_class("plato")(device="cpu", input_clip=-1.0)


@pytest.mark.parametrize("policy_type", TYPES)
def test_residual_pose_makes_a_zero_output_hold_the_robot_where_it_is(play, policy_type):
    """With ``residual_pose`` the network's output is the waypoint's offset from the robot's pose: a
    head that outputs 0 commands the robot's own (x, y) in world units, and the grab stays absolute."""
    meta = metadata(play)
    torch.manual_seed(0)
    config = PreTrainedConfig.get_choice_class(policy_type)(device="cpu", residual_pose=True)
    policy = make_policy(config, ds_meta=meta)
    preprocess, postprocess = make_pre_post_processors(policy.config, dataset_stats=meta.stats)
    last = policy.policy.head[-1]
    torch.nn.init.zeros_(last.weight)
    torch.nn.init.zeros_(last.bias)
    policy.eval()
    robot = torch.from_numpy(np.array([[120.0, 340.0, 5.0, -3.0, 1.0], [400.0, 80.0, 0.0, 0.0, 0.0]], np.float32))
    obs = preprocess({OBS_STATE: robot, OBS_ENV_STATE: torch.zeros(2, 8), OBS_GOAL: torch.zeros(2, 8)})
    action = postprocess(policy.select_action(obs))
    torch.testing.assert_close(action[:, :2], robot[:, :2], atol=1e-2, rtol=1e-5)
    grab_mean = float(np.asarray(meta.stats[ACTION]["mean"]).reshape(-1)[2])
    torch.testing.assert_close(action[:, 2], torch.full((2,), grab_mean), atol=1e-4, rtol=1e-5)
    plain = make_policy(PreTrainedConfig.get_choice_class(policy_type)(device="cpu"), ds_meta=meta)
    torch.nn.init.zeros_(plain.policy.head[-1].weight)
    torch.nn.init.zeros_(plain.policy.head[-1].bias)
    plain.eval()
    held = postprocess(plain.select_action(obs))  # without it a zero output is the mean waypoint, not the robot's
    assert not torch.allclose(held[:, :2], robot[:, :2], atol=1.0)


def test_residual_pose_survives_the_checkpoint_and_refuses_a_hidden_pose(play, tmp_path):
    meta = metadata(play)
    torch.manual_seed(0)
    policy = make_policy(PreTrainedConfig.get_choice_class("plato")(device="cpu", residual_pose=True), ds_meta=meta)
    assert policy.stay_matrix.abs().sum() > 0
    policy.save_pretrained(tmp_path / "model")
    loaded = get_policy_class("plato").from_pretrained(tmp_path / "model")
    torch.testing.assert_close(loaded.stay_matrix, policy.stay_matrix)
    torch.testing.assert_close(loaded.stay_offset, policy.stay_offset)
    obs = observation(batch=2, seed=4)
    policy.eval(), loaded.eval()
    torch.testing.assert_close(loaded.select_action(obs), policy.select_action(obs))
    hidden = PreTrainedConfig.get_choice_class("plato")(
        device="cpu", residual_pose=True, masked_policy_inputs=["observation.state.x"]
    )
    with pytest.raises(ValueError, match=r"masked_policy_inputs hides \['x'\]"):
        make_policy(hidden, ds_meta=meta)


def test_goal_statistics_must_be_known():
    with pytest.raises(ValueError, match="goal_statistics must be one of"):
        PreTrainedConfig.get_choice_class("plato")(device="cpu", goal_statistics="episode")


def test_a_constant_feature_normalises_to_zero_not_to_hundreds():
    """The waypoint roll is always pi; a float32 mean a little off pi must not become a huge input
    (Playroom3D's smoke benchmark had NaNs from it)."""
    from lerobot.configs import NormalizationMode
    from lerobot.processor import NormalizerProcessorStep, TransitionKey, create_transition

    from plato_lerobot.policies.common.processing import guard_constant_features, normalising_stats

    stats = {ACTION: {"mean": np.array([3.1416004, 0.3]), "std": np.array([0.0, 0.1])}}
    step = NormalizerProcessorStep(
        features={ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(2,))},
        norm_map={FeatureType.ACTION: NormalizationMode.MEAN_STD},
        stats=guard_constant_features(stats),
    )
    action = torch.tensor([[np.pi, 0.4]], dtype=torch.float32)
    out = step(create_transition(observation={}, action=action))[TransitionKey.ACTION]
    assert abs(float(out[0, 0])) < 1e-4 and abs(float(out[0, 1]) - 1.0) < 1e-4
    assert guard_constant_features(None) is None
    assert normalising_stats(stats, "object_state")[ACTION]["std"].tolist() == [1.0, 0.1], (
        "every policy's stats are guarded"
    )


def test_changepoints_are_where_the_action_changes_or_an_episode_starts():
    from plato_lerobot.policies.common.batching import action_changepoints

    action = np.array([[0, 0, 0], [0, 0, 0], [5, 0, 0], [5, 0, 0], [5, 0, 1], [5, 0, 1]], np.float32)
    offsets = np.array([0, 3, 6])
    assert action_changepoints(action, offsets).tolist() == [True, False, True, True, True, False]


def test_changepoint_weight_shifts_the_loss_towards_changepoints(play):
    """Same draw, same weights: w = 1 is the plain mean, and w > 1 moves the loss towards the
    error on the changepoint frames."""
    meta = metadata(play)
    losses = {}
    for weight in (1.0, 1000.0):
        torch.manual_seed(0)
        config = PreTrainedConfig.get_choice_class("play_gcbc")(device="cpu", changepoint_weight=weight)
        policy = make_policy(config, ds_meta=meta)
        sample = policy.draw(np.random.default_rng(0), 64)
        losses[weight], _ = policy.action_loss(sample.main, None)
        steps = sample.main.robot.shape[1] - 1
        goal = sample.main.goal[:, None].expand(-1, steps, -1)
        states = policy.masked_states(sample.main.robot[:, :steps], sample.main.objects[:, :steps])
        predicted, _ = policy.policy(torch.cat([states, goal], dim=-1))
        error = (predicted - sample.main.action[:, :steps]).abs().mean(dim=-1)
        changepoint = sample.main.changepoint[:, :steps]
    torch.testing.assert_close(losses[1.0], error.mean(dim=1))
    rows = changepoint.any(dim=1)
    on_changepoints = (error * changepoint).sum(dim=1)[rows] / changepoint.sum(dim=1)[rows]
    torch.testing.assert_close(losses[1000.0][rows], on_changepoints, atol=0.02, rtol=0.02)


@pytest.mark.parametrize("policy_type", ["plato", "plato_pre", "play_gcbc"])
def test_loss_decreases_and_is_deterministic(play, policy_type):
    torch.manual_seed(0)
    policy = make_policy(PreTrainedConfig.get_choice_class(policy_type)(device="cpu"), ds_meta=metadata(play))
    optimizer = torch.optim.Adam(policy.parameters(), lr=2e-3)
    held_out = {"index": torch.arange(64)}
    before, _ = policy.forward(held_out)
    torch.testing.assert_close(before, policy.forward(held_out)[0])  # same anchors, same draw
    for step in range(40):
        loss, _ = policy.forward({"index": torch.randint(0, 800, (32,), generator=torch.Generator().manual_seed(step))})
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    after, _ = policy.forward(held_out)
    assert after < 0.8 * before


def test_mixture_head_with_one_component_is_the_l1_head():
    """K = 1: the mixture's loss is the L1 head's exactly, so the two heads train on one scale."""
    out, target = torch.randn(4, 7, 3), torch.randn(4, 7, 3)
    mixture = WaypointMixture(action_dim=3, components=1, scale=0.05)
    logit = torch.randn(4, 7, 1)
    torch.testing.assert_close(mixture.loss(torch.cat([logit, out], -1), target), L1Waypoint(3).loss(out, target))
    torch.testing.assert_close(mixture.action(torch.cat([logit, out], -1)), out)


def test_mixture_head_keeps_both_moves_and_acts_on_the_likelier():
    """One input, two next moves (stop: 70 %, strike: 30 %): the mixture learns both waypoints and
    their weights, and acts on the stop."""
    torch.manual_seed(0)
    stop, strike = torch.tensor([0.0, 0.0]), torch.tensor([1.0, 0.6])
    targets = torch.where(torch.rand(512, 1) < 0.7, stop, strike)
    mixture = WaypointMixture(action_dim=2, components=3, scale=0.05)
    out = torch.zeros(mixture.out_dim, requires_grad=True)
    with torch.no_grad():
        out[3:] = torch.randn(6) * 0.3  # the means start apart, as a network's outputs do
    optimizer = torch.optim.Adam([out], lr=0.05)
    for _ in range(400):
        loss = mixture.loss(out.expand(512, -1), targets).mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    log_weights, means = mixture.split(out.detach())
    for move, share in ((stop, 0.7), (strike, 0.3)):
        near = (means - move).abs().max(dim=-1).values < 0.05
        assert near.any() and abs(float(log_weights.exp()[near].sum()) - share) < 0.05
    torch.testing.assert_close(mixture.action(out.detach()), stop, atol=0.05, rtol=0)


def test_a_policy_with_the_mixture_head_trains_acts_and_reloads(play, tmp_path):
    torch.manual_seed(0)
    config = PreTrainedConfig.get_choice_class("plato")(device="cpu", action_head="mixture", action_components=3)
    policy = make_policy(config, ds_meta=metadata(play))
    assert policy.policy.head[-1].out_features == 3 * (3 + 1)
    optimizer = torch.optim.Adam(policy.parameters(), lr=2e-3)
    held_out = {"index": torch.arange(64)}
    before, info = policy.forward(held_out)
    assert 0.0 < info["l1"] < 5.0 and "l1_pre" in info
    for step in range(40):
        loss, _ = policy.forward({"index": torch.randint(0, 800, (32,), generator=torch.Generator().manual_seed(step))})
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    assert policy.forward(held_out)[0] < 0.8 * before
    policy.save_pretrained(tmp_path / "model")
    reloaded = get_policy_class("plato").from_pretrained(tmp_path / "model")
    obs = observation(batch=2, seed=3)
    policy.reset()
    reloaded.reset()
    actions = torch.stack([policy.select_action(obs) for _ in range(5)])
    assert actions.shape == (5, 2, 3)
    torch.testing.assert_close(torch.stack([reloaded.select_action(obs) for _ in range(5)]), actions)


def test_mixture_head_options_are_checked():
    plato = PreTrainedConfig.get_choice_class("plato")
    with pytest.raises(ValueError, match="action_head must be one of"):
        plato(device="cpu", action_head="gmm")
    with pytest.raises(ValueError, match="action_components >= 1"):
        plato(device="cpu", action_head="mixture", action_components=0)
    with pytest.raises(ValueError, match="train with one of the two"):
        plato(device="cpu", action_head="mixture", residual_pose=True)


def test_windows_per_frame_draws_that_many_windows_per_loaded_frame(play):
    config = PreTrainedConfig.get_choice_class("plato")(device="cpu", windows_per_frame=3)
    policy = make_policy(config, ds_meta=metadata(play))
    per_sample, _ = policy.forward({"index": torch.arange(4)}, reduction="none")
    assert per_sample.shape == (12,)
    torch.testing.assert_close(per_sample, policy.forward({"index": torch.arange(4)}, reduction="none")[0])
    with pytest.raises(ValueError, match="windows_per_frame"):
        PreTrainedConfig.get_choice_class("plato")(device="cpu", windows_per_frame=0)


def test_reloaded_checkpoint_gives_the_same_actions_in_a_fresh_process(play, tmp_path):
    torch.manual_seed(0)
    policy = make_policy(PreTrainedConfig.get_choice_class("plato")(device="cpu"), ds_meta=metadata(play))
    policy.save_pretrained(tmp_path / "model")
    obs = observation(batch=2, seed=3)
    torch.save(obs, tmp_path / "obs.pt")
    policy.reset()
    expected = torch.stack([policy.select_action(obs) for _ in range(25)])
    code = (
        "import sys, torch, lerobot_policy_plato\n"
        "from lerobot.policies.pretrained import PreTrainedPolicy\n"
        "from lerobot.policies.factory import get_policy_class\n"
        f"p = get_policy_class('plato').from_pretrained({str(tmp_path / 'model')!r})\n"
        f"obs = torch.load({str(tmp_path / 'obs.pt')!r})\n"
        "torch.save(torch.stack([p.select_action(obs) for _ in range(25)]), sys.argv[1])\n"
    )
    run([sys.executable, "-c", code, str(tmp_path / "actions.pt")])
    torch.testing.assert_close(torch.load(tmp_path / "actions.pt"), expected)
    state = json.loads((tmp_path / "model" / "config.json").read_text())
    assert state["type"] == "plato" and state["goal_names"][0] == "x"


def lerobot_train(play, out: Path, policy_type: str, steps: int, *extra: str) -> str:
    return run(
        [
            str(BIN / "lerobot-train"),
            f"--policy.type={policy_type}",
            "--dataset.repo_id=local/segmented",
            f"--dataset.root={play['segmented']}",
            "--policy.device=cpu",
            "--policy.push_to_hub=false",
            "--batch_size=8",
            f"--steps={steps}",
            f"--save_freq={steps}",
            "--log_freq=2",
            "--num_workers=0",
            f"--output_dir={out}",
            *extra,
        ]
    )


@pytest.mark.parametrize("policy_type", ["play_lmp", "play_gcbc"])
def test_lerobot_train_discovers_and_trains(play, tmp_path, policy_type):
    log = lerobot_train(play, tmp_path / "out", policy_type, 4)
    assert "sample_s" in log
    assert (tmp_path / "out" / "checkpoints" / "last" / "pretrained_model" / "model.safetensors").exists()


@pytest.mark.slow  # default suite under 15 minutes on 2 cores; `make test-all` runs it
def test_lerobot_train_plato_with_in_training_evaluation_then_rollout_from_the_checkpoint(play, tmp_path):
    out = tmp_path / "out"
    log = lerobot_train(
        play,
        out,
        "plato",
        4,
        "--env.type=plato_block2d",
        "--env.task=push_left",
        "--env_eval_freq=4",
        "--eval.n_episodes=1",
        "--eval.batch_size=1",
    )
    assert "running_success_rate" in log  # the in-training rollout ran
    model = out / "checkpoints" / "last" / "pretrained_model"
    assert not any("sampler" in line for line in (model / "config.json").read_text().splitlines())
    code = (
        "import gymnasium as gym, torch, lerobot_policy_plato\n"
        "from lerobot.policies.factory import get_policy_class, make_pre_post_processors\n"
        "from lerobot.envs.utils import preprocess_observation\n"
        f"path = {str(model)!r}\n"
        "policy = get_policy_class('plato').from_pretrained(path)\n"
        "pre, post = make_pre_post_processors(policy.config, pretrained_path=path)\n"
        "env = gym.make('plato/Block2D-v0', task='push_left')\n"
        "obs, _ = env.reset(seed=0)\n"
        "for _ in range(25):\n"
        "    batch = pre(preprocess_observation({k: v[None] for k, v in obs.items()}))\n"
        "    action = post(policy.select_action(batch))\n"
        "    obs, *_ = env.step(action[0].numpy())\n"
        "print('ROLLOUT_OK', tuple(action.shape))\n"
    )
    assert "ROLLOUT_OK (1, 3)" in run([sys.executable, "-c", code])


@pytest.mark.slow  # default suite under 15 minutes on 2 cores; `make test-all` runs it
def test_resume_continues_the_same_run(play, tmp_path):
    straight, resumed = tmp_path / "straight", tmp_path / "resumed"
    lerobot_train(play, straight, "plato", 4, "--save_freq=2")
    lerobot_train(play, resumed, "plato", 2)
    config = resumed / "checkpoints" / "last" / "pretrained_model" / "train_config.json"
    run([str(BIN / "lerobot-train"), f"--config_path={config}", "--resume=true", "--steps=4"])
    from safetensors.torch import load_file

    a = load_file(straight / "checkpoints" / "000004" / "pretrained_model" / "model.safetensors")
    b = load_file(resumed / "checkpoints" / "000004" / "pretrained_model" / "model.safetensors")
    for key in a:
        torch.testing.assert_close(a[key], b[key], msg=key)


@pytest.mark.slow  # default suite under 15 minutes on 2 cores; `make test-all` runs it
def test_two_process_training_with_torchrun(play, tmp_path):
    if shutil.which("torchrun", path=str(BIN)) is None:
        pytest.skip("torchrun not installed")
    log = run(
        [
            str(BIN / "torchrun"),
            "--nproc_per_node",
            "2",
            str(BIN / "lerobot-train"),
            "--policy.type=plato",
            "--dataset.repo_id=local/segmented",
            f"--dataset.root={play['segmented']}",
            "--policy.device=cpu",
            "--policy.push_to_hub=false",
            "--batch_size=4",
            "--steps=3",
            "--save_freq=3",
            "--log_freq=1",
            "--num_workers=0",
            f"--output_dir={tmp_path / 'out'}",
        ],
        timeout=400,
    )
    assert "4 x 2 = 8" in log
    assert np.isfinite(float(log.split("loss:")[-1].split()[0]))


def test_training_flushes_subnormals(play):
    """Zero-gradient weights by design (the posterior's top reverse GRU layer) leave Adam moments
    that decay into float32 subnormals, 3x slower on x86: a training policy flushes them."""
    if not torch.set_flush_denormal(False):
        pytest.skip("this CPU cannot flush subnormals")
    subnormal = torch.tensor([1e-39])
    try:
        assert (subnormal * 1.0).item() != 0.0
        policy = make_policy(PreTrainedConfig.get_choice_class("plato")(device="cpu"), ds_meta=metadata(play))
        assert (subnormal * 1.0).item() == 0.0
        loss, _ = policy.forward({"index": torch.arange(8)})
        loss.backward()
        gru = policy.posterior.gru
        top_reverse = getattr(gru, f"weight_hh_l{gru.num_layers - 1}_reverse")
        assert top_reverse.grad is not None and torch.count_nonzero(top_reverse.grad) == 0
        assert torch.count_nonzero(gru.weight_hh_l0_reverse.grad) > 0
    finally:
        torch.set_flush_denormal(False)

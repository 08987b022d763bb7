"""Goal-conditioned ACT / Diffusion Policy (gc_act, gc_diffusion), the noise options, and their
place in plato-benchmark and the example.

Unit tests use LeRobot's own classes and our processor step directly; the end-to-end tests record a
tiny Block2D play dataset with plato-record's module, segment it, and run the real lerobot-train /
lerobot-eval / example script in subprocesses. Nothing of our code paths is mocked.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from unittest import mock

import gymnasium as gym
import numpy as np
import pytest
import torch
from lerobot.configs import FeatureType, PipelineFeatureType, PolicyFeature, PreTrainedConfig
from lerobot.datasets import LeRobotDatasetMetadata
from lerobot.policies.act.configuration_act import ACTConfig
from lerobot.policies.act.modeling_act import ACTPolicy
from lerobot.policies.diffusion.configuration_diffusion import DiffusionConfig
from lerobot.policies.diffusion.modeling_diffusion import DiffusionPolicy
from lerobot.policies.factory import get_policy_class, make_policy, make_pre_post_processors
from lerobot.processor import PolicyProcessorPipeline

import lerobot_policy_plato  # noqa: F401  (registers the policy and env types, as LeRobot's CLIs do)
from plato_lerobot import features as F
from plato_lerobot.features import ACTION, INTERACTION_END, INTERACTION_START, OBS_ENV_STATE, OBS_GOAL, OBS_STATE
from plato_lerobot.policies.common.batching import Windows
from plato_lerobot.policies.common.goal_conditioning import AppendGoalStep, HindsightGoals
from plato_lerobot.policies.common.sampler import EpisodeSelectionError
from plato_lerobot.worlds.lerobot_envs import ObjectStateNoise, env_config_class
from plato_lerobot.worlds.registry import WORLDS

from helpers import BIN, REPO, run

GC_TYPES = ("gc_act", "gc_diffusion")
ROBOT, OBJECTS = 5, 8


def make_config(policy_type: str, **kwargs) -> PreTrainedConfig:
    config = PreTrainedConfig.get_choice_class(policy_type)(device="cpu", push_to_hub=False, **kwargs)
    config.input_features = {
        OBS_STATE: PolicyFeature(FeatureType.STATE, (ROBOT,)),
        OBS_ENV_STATE: PolicyFeature(FeatureType.ENV, (OBJECTS,)),
        OBS_GOAL: PolicyFeature(FeatureType.STATE, (OBJECTS,)),
    }
    config.output_features = {ACTION: PolicyFeature(FeatureType.ACTION, (3,))}
    return config


@pytest.fixture(scope="module")
def play(block2d_play, tmp_path_factory) -> dict[str, Path]:
    """A recorded Block2D play dataset (4 episodes) and its segmented copy (conftest.py), and a folder for runs."""
    return {**block2d_play, "root": tmp_path_factory.mktemp("gc_runs")}


def metadata(play) -> LeRobotDatasetMetadata:
    return LeRobotDatasetMetadata("local/segmented", root=play["segmented"])


# --- registration, config, processor step ------------------------------------------------


@pytest.mark.parametrize(
    "policy_type, config_base, policy_base",
    [("gc_act", ACTConfig, ACTPolicy), ("gc_diffusion", DiffusionConfig, DiffusionPolicy)],
)
def test_types_are_thin_subclasses_of_lerobots_own(policy_type, config_base, policy_base):
    policy_cls = get_policy_class(policy_type)
    config = make_config(policy_type)
    assert policy_cls.name == policy_type == config.type and type(config) is policy_cls.config_class
    assert isinstance(config, config_base) and issubclass(policy_cls, policy_base)
    assert config.goal_source == "hindsight" and config.state_noise_std == 0.0


@pytest.mark.parametrize("policy_type", GC_TYPES)
def test_model_sees_object_state_and_goal_in_one_input(policy_type):
    config = make_config(policy_type)
    policy = get_policy_class(policy_type)(config)
    assert config.input_features[OBS_ENV_STATE].shape == (OBJECTS,)  # what the normaliser sees
    assert config.env_state_feature.shape == (2 * OBJECTS,)  # what the network reads
    if policy_type == "gc_act":
        assert policy.model.encoder_env_state_input_proj.in_features == 2 * OBJECTS
    else:  # the U-Net's FiLM condition: diffusion step embedding + n_obs_steps x (robot, object state + goal)
        cond = next(p for n, p in policy.diffusion.unet.named_parameters() if n.endswith("cond_encoder.1.weight"))
        assert cond.shape[1] == config.diffusion_step_embed_dim + config.n_obs_steps * (ROBOT + 2 * OBJECTS)


def test_missing_goal_is_refused_with_the_fix():
    config = make_config("gc_act")
    del config.input_features[OBS_GOAL]
    with pytest.raises(ValueError, match="plato-segment"):
        get_policy_class("gc_act")(config)
    config = make_config("gc_act")
    config.input_features[OBS_GOAL] = PolicyFeature(FeatureType.STATE, (OBJECTS + 1,))
    with pytest.raises(ValueError, match="the goal must be an object state"):
        get_policy_class("gc_act")(config)
    with pytest.raises(ValueError, match="goal_source"):
        make_config("gc_act", goal_source="future")
    with pytest.raises(ValueError, match="state_noise_keys"):
        make_config("gc_diffusion", state_noise_keys=["observation.velocity"])


def test_append_goal_step_concatenates_broadcasts_and_drops_the_goal():
    step = AppendGoalStep()
    objects, goal = torch.randn(3, OBJECTS), torch.randn(3, OBJECTS)
    out = step.observation({OBS_STATE: torch.zeros(3, ROBOT), OBS_ENV_STATE: objects, OBS_GOAL: goal})
    assert OBS_GOAL not in out and torch.equal(out[OBS_ENV_STATE], torch.cat([objects, goal], -1))
    one = torch.randn(OBJECTS)  # a single world's goal stays 1-D after LeRobot's batch step
    out = step.observation({OBS_ENV_STATE: objects, OBS_GOAL: one})
    assert torch.equal(out[OBS_ENV_STATE][:, OBJECTS:], one.expand(3, -1))
    windows = torch.randn(3, 2, OBJECTS)  # diffusion's observation window
    out = step.observation({OBS_ENV_STATE: windows, OBS_GOAL: torch.randn(3, 2, OBJECTS)})
    assert out[OBS_ENV_STATE].shape == (3, 2, 2 * OBJECTS)
    with pytest.raises(KeyError, match="observation.goal"):
        step.observation({OBS_ENV_STATE: objects})
    features = {
        PipelineFeatureType.OBSERVATION: {
            OBS_ENV_STATE: PolicyFeature(FeatureType.ENV, (OBJECTS,)),
            OBS_GOAL: PolicyFeature(FeatureType.STATE, (OBJECTS,)),
        }
    }
    seen = step.transform_features(features)[PipelineFeatureType.OBSERVATION]
    assert set(seen) == {OBS_ENV_STATE} and seen[OBS_ENV_STATE].shape == (2 * OBJECTS,)


@pytest.mark.parametrize("policy_type", GC_TYPES)
def test_goal_step_is_saved_with_the_processors_and_the_policy_round_trips(policy_type, tmp_path):
    config = make_config(policy_type)
    stats = {
        key: {
            "mean": torch.zeros(f.shape),
            "std": torch.ones(f.shape),
            "min": -torch.ones(f.shape),
            "max": torch.ones(f.shape),
        }
        for key, f in {**config.input_features, **config.output_features}.items()
    }
    policy = get_policy_class(policy_type)(config)
    pre, post = make_pre_post_processors(config, dataset_stats=stats)
    policy.save_pretrained(tmp_path)
    pre.save_pretrained(tmp_path)
    post.save_pretrained(tmp_path)
    saved = json.loads((tmp_path / "policy_preprocessor.json").read_text())
    assert saved["steps"][-1]["registry_name"] == "plato_append_goal_to_environment_state"
    loaded_pre = PolicyProcessorPipeline.from_pretrained(tmp_path, config_filename="policy_preprocessor.json")
    loaded = get_policy_class(policy_type).from_pretrained(tmp_path)
    obs = {OBS_STATE: torch.randn(ROBOT), OBS_ENV_STATE: torch.randn(OBJECTS), OBS_GOAL: torch.randn(OBJECTS)}
    for module in (policy, loaded):
        module.eval()
        module.reset()
    torch.manual_seed(0)
    expected = policy.select_action(pre(dict(obs)))
    torch.manual_seed(0)
    assert torch.allclose(loaded.select_action(loaded_pre(dict(obs))), expected, atol=1e-6)


# --- training goal and noise --------------------------------------------------------------


def test_hindsight_goals_are_future_object_states_of_the_same_episode(play):
    meta = metadata(play)
    config = make_config("gc_act", hindsight_horizon=6)
    goals = HindsightGoals(play["segmented"], config, meta.stats)
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.concat_tables(
        pq.read_table(f, columns=["index", "episode_index", OBS_ENV_STATE])
        for f in sorted(play["segmented"].glob("data/*/*.parquet"))
    ).sort_by("index")
    episode = table.column("episode_index").to_numpy()
    objects = np.stack(table.column(OBS_ENV_STATE).to_numpy(zero_copy_only=False)).astype(np.float32)
    mean, std = (np.asarray(meta.stats[OBS_GOAL][k], dtype=np.float32) for k in ("mean", "std"))
    anchors = np.arange(len(episode))
    drawn = goals.draw(anchors, np.random.default_rng(0)).numpy()
    rng = np.random.default_rng(0)
    ahead = rng.integers(1, 6, size=len(anchors))
    for t in anchors:
        last = np.flatnonzero(episode == episode[t])[-1]
        g = min(t + ahead[t], last)
        assert episode[g] == episode[t] and (g > t or t == last) and g - t <= 5
        np.testing.assert_allclose(drawn[t], (objects[g] - mean) / (std + 1e-8), rtol=1e-4, atol=1e-4)


def test_hindsight_goals_at_contact_end_are_the_states_the_contacts_leave(play):
    """``mid_contact_goal=contact_end``: a goal drawn inside a contact run is the object state of the first frame after it."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    meta = metadata(play)
    plain = HindsightGoals(play["segmented"], make_config("gc_act", hindsight_horizon=6), meta.stats)
    moved = HindsightGoals(
        play["segmented"], make_config("gc_act", hindsight_horizon=6, mid_contact_goal="contact_end"), meta.stats
    )
    columns = ["index", "episode_index", INTERACTION_START, INTERACTION_END]
    table = pa.concat_tables(
        pq.read_table(f, columns=columns) for f in sorted(play["segmented"].glob("data/*/*.parquet"))
    ).sort_by("index")
    episode, start, end = (table.column(c).to_numpy().reshape(-1) for c in columns[1:])
    first = {e: int(np.flatnonzero(episode == e)[0]) for e in np.unique(episode)}
    anchors = np.arange(len(episode))
    ahead = np.random.default_rng(0).integers(1, 6, size=len(anchors))
    drawn = moved.draw(anchors, np.random.default_rng(0)).numpy()
    moved_count = 0
    for t in anchors:
        last = np.flatnonzero(episode == episode[t])[-1]
        g = min(t + ahead[t], last)
        local = g - first[episode[g]]
        if start[g] >= 0 and start[g] <= local < end[g]:
            g, moved_count = min(first[episode[g]] + end[g], last), moved_count + 1
        np.testing.assert_allclose(drawn[t], plain.goals[g].numpy(), rtol=1e-6, atol=1e-6)
    assert moved_count > 0


@pytest.mark.parametrize("policy_type", GC_TYPES)
def test_training_goal_and_noise_act_on_their_parts_only(play, policy_type):
    meta = metadata(play)
    n_obs = 2 if policy_type == "gc_diffusion" else None

    def batch():
        g = torch.Generator().manual_seed(1)
        shape = (4, n_obs) if n_obs else (4,)
        return {
            OBS_STATE: torch.randn(*shape, ROBOT, generator=g),
            OBS_ENV_STATE: torch.randn(*shape, 2 * OBJECTS, generator=g),
            "index": torch.tensor([0, 5, 50, 100]),
        }

    def policy(**kwargs):  # on the batch LeRobot's loader built (not from memory: that is the next test's)
        config_class = PreTrainedConfig.get_choice_class(policy_type)
        return make_policy(
            config_class(device="cpu", push_to_hub=False, chunks_from_memory=False, **kwargs), ds_meta=meta
        )

    original = batch()
    same = policy(goal_source="dataset").goal_conditioned_batch(original)
    zero = policy(goal_source="dataset", state_noise_std=0.0, state_noise_keys=[OBS_STATE, OBS_ENV_STATE, OBS_GOAL])
    if n_obs:  # the current frame's column goal for the whole observation window, nothing else changed
        for out in (same, zero.goal_conditioned_batch(original)):
            assert torch.equal(out[OBS_STATE], original[OBS_STATE])
            assert torch.equal(out[OBS_ENV_STATE][:, -1], original[OBS_ENV_STATE][:, -1])
            assert torch.equal(out[OBS_ENV_STATE][:, 0, :OBJECTS], original[OBS_ENV_STATE][:, 0, :OBJECTS])
            assert torch.equal(out[OBS_ENV_STATE][:, 0, OBJECTS:], original[OBS_ENV_STATE][:, 1, OBJECTS:])
        original[OBS_ENV_STATE][:, 0, OBJECTS:] = original[OBS_ENV_STATE][:, 1, OBJECTS:]
    else:  # dataset goal, no noise: the batch LeRobot built, untouched
        assert same is original and zero.goal_conditioned_batch(original) is original
    hindsight = policy().goal_conditioned_batch(batch())
    assert torch.equal(hindsight[OBS_STATE], original[OBS_STATE])
    assert torch.equal(hindsight[OBS_ENV_STATE][..., :OBJECTS], original[OBS_ENV_STATE][..., :OBJECTS])
    assert not torch.equal(hindsight[OBS_ENV_STATE][..., OBJECTS:], original[OBS_ENV_STATE][..., OBJECTS:])
    if n_obs:  # one goal for the whole observation window
        assert torch.equal(hindsight[OBS_ENV_STATE][:, 0, OBJECTS:], hindsight[OBS_ENV_STATE][:, 1, OBJECTS:])
    noisy = policy(goal_source="dataset", state_noise_std=0.5, state_noise_keys=[OBS_ENV_STATE]).goal_conditioned_batch(
        batch()
    )
    assert torch.equal(noisy[OBS_STATE], original[OBS_STATE])
    assert torch.equal(noisy[OBS_ENV_STATE][..., OBJECTS:], original[OBS_ENV_STATE][..., OBJECTS:])  # goal part
    delta = noisy[OBS_ENV_STATE][..., :OBJECTS] - original[OBS_ENV_STATE][..., :OBJECTS]
    assert 0.3 < delta.std().item() < 0.7
    robot = policy(goal_source="dataset", state_noise_std=0.5, state_noise_keys=[OBS_STATE]).goal_conditioned_batch(
        batch()
    )
    assert not torch.equal(robot[OBS_STATE], original[OBS_STATE])
    assert torch.equal(robot[OBS_ENV_STATE], original[OBS_ENV_STATE])
    loss, _ = policy(state_noise_std=0.1).forward({**batch(), **action_batch(policy_type)})
    assert torch.isfinite(loss)


@pytest.mark.parametrize("policy_type", GC_TYPES)
def test_masked_policy_inputs_hide_the_ego_velocity_in_training_and_in_the_saved_preprocessor(
    play, policy_type, tmp_path
):
    """``masked_policy_inputs``: the named entries read 0 in the training batch from memory (after the noise) and
    after the checkpoint's preprocessor, which keeps them hidden when reloaded; everything else is untouched."""
    meta = metadata(play)
    config_class = PreTrainedConfig.get_choice_class(policy_type)
    hidden = ["observation.state.vx", "observation.state.vy"]
    velocity = [2, 3]  # Block2D's agent_pos: x, y, vx, vy, grab

    def policy(**kwargs):
        return make_policy(config_class(device="cpu", push_to_hub=False, state_noise_std=0.5, **kwargs), ds_meta=meta)

    masked, plain = policy(masked_policy_inputs=hidden), policy()
    anchors = {"index": torch.tensor([0, 5, 50, 100])}
    batch, reference = masked.goal_conditioned_batch(anchors), plain.goal_conditioned_batch(anchors)
    assert masked.config.robot_names == ["x", "y", "vx", "vy", "grab"]
    assert torch.all(batch[OBS_STATE][..., velocity] == 0.0)
    assert torch.all(reference[OBS_STATE][..., velocity] != 0.0)  # the noise and the data put values there
    keep = [0, 1, 4]
    assert torch.equal(batch[OBS_STATE][..., keep], reference[OBS_STATE][..., keep])
    assert torch.equal(batch[OBS_ENV_STATE], reference[OBS_ENV_STATE])
    assert torch.isfinite(masked.forward({**anchors, **action_batch(policy_type)})[0])

    pre, _ = make_pre_post_processors(masked.config, dataset_stats=meta.stats)
    pre.save_pretrained(tmp_path)
    saved = json.loads((tmp_path / "policy_preprocessor.json").read_text())
    names = [step.get("registry_name") for step in saved["steps"]]
    assert names[-2:] == ["plato_mask_policy_inputs", "plato_append_goal_to_environment_state"]
    loaded = PolicyProcessorPipeline.from_pretrained(tmp_path, config_filename="policy_preprocessor.json")
    plain_pre, _ = make_pre_post_processors(plain.config, dataset_stats=meta.stats)
    obs = {OBS_STATE: torch.randn(ROBOT) * 50, OBS_ENV_STATE: torch.randn(OBJECTS), OBS_GOAL: torch.randn(OBJECTS)}
    out, unmasked = loaded(dict(obs)), plain_pre(dict(obs))
    assert torch.all(out[OBS_STATE][..., velocity] == 0.0) and torch.all(unmasked[OBS_STATE][..., velocity] != 0.0)
    assert torch.equal(out[OBS_STATE][..., keep], unmasked[OBS_STATE][..., keep])
    assert torch.equal(out[OBS_ENV_STATE], unmasked[OBS_ENV_STATE])

    with pytest.raises(ValueError, match=r"masked_policy_inputs entry 'observation.state.speed'.*'vx'"):
        policy(masked_policy_inputs=["observation.state.speed"])


def lerobot_loader_batch(policy_type: str, meta, anchors: list[int], **kwargs) -> tuple[dict, object]:
    """Frames ``anchors`` through LeRobot's loader (the model's own delta timestamps) and the policy's
    preprocessor, as lerobot-train feeds them, and a policy trained that way."""
    from lerobot.datasets import LeRobotDataset
    from lerobot.datasets.factory import resolve_delta_timestamps
    from torch.utils.data import default_collate

    config = PreTrainedConfig.get_choice_class(policy_type)(
        device="cpu", push_to_hub=False, chunks_from_memory=False, **kwargs
    )
    policy = make_policy(config, ds_meta=meta)
    dataset = LeRobotDataset("local/segmented", root=meta.root, delta_timestamps=resolve_delta_timestamps(config, meta))
    preprocessor, _ = make_pre_post_processors(config, dataset_stats=meta.stats)
    return preprocessor(default_collate([dataset[i] for i in anchors])), policy


@pytest.mark.parametrize("policy_type", GC_TYPES)
def test_training_samples_from_memory_equal_lerobots_loader(play, policy_type):
    """chunks_from_memory (the default): the batch built from the columns in memory is LeRobot's loader plus the
    preprocessor, key by key, at episode starts and ends (clamped frames, pads) too; and the loss on it is the same."""
    meta = metadata(play)
    ends = np.cumsum([meta.episodes[e]["length"] for e in range(meta.total_episodes)])
    anchors = sorted({0, 1, int(ends[0]) - 1, int(ends[0]), int(ends[0]) + 1, int(ends[1]) - 2, int(ends[-1]) - 1, 77})
    expected, loader = lerobot_loader_batch(policy_type, meta, anchors, goal_source="dataset")
    memory = make_policy(
        PreTrainedConfig.get_choice_class(policy_type)(device="cpu", push_to_hub=False, goal_source="dataset"),
        ds_meta=meta,
    )
    assert memory.config.action_delta_indices is None and loader.config.action_delta_indices is not None
    built = memory.chunks.batch(np.asarray(anchors))
    for key in (OBS_STATE, OBS_ENV_STATE, ACTION, "action_is_pad"):
        assert built[key].shape == expected[key].shape, key
        torch.testing.assert_close(built[key], expected[key], rtol=1e-6, atol=1e-6, msg=key)
    assert expected["action_is_pad"].any() and not expected["action_is_pad"].all()  # the last frames' chunks pad
    loader.load_state_dict(memory.state_dict())
    losses = []
    for policy, batch in ((loader, expected), (memory, {"index": torch.tensor(anchors)})):
        torch.manual_seed(0)
        losses.append(policy.forward(batch)[0].item())
    assert losses[0] == pytest.approx(losses[1], rel=1e-5)


def test_windows_per_frame_draws_extra_samples_from_the_frames_lerobot_samples(play):
    meta = metadata(play)
    config = PreTrainedConfig.get_choice_class("gc_diffusion")(device="cpu", push_to_hub=False, windows_per_frame=3)
    policy = make_policy(config, ds_meta=meta)
    loaded = torch.tensor([3, 40, 200, 310])
    batch = policy.goal_conditioned_batch({"index": loaded})
    assert batch[OBS_STATE].shape == (12, 2, ROBOT) and batch[ACTION].shape[:2] == (12, 16)
    assert torch.equal(batch["index"][:4], loaded)
    ends = np.cumsum([meta.episodes[e]["length"] for e in range(meta.total_episodes)])
    extra = batch["index"][4:].numpy()
    assert all(np.searchsorted(ends, t, side="right") == np.searchsorted(ends, t + 7, side="right") for t in extra)
    assert torch.equal(policy.goal_conditioned_batch({"index": loaded})[ACTION], batch[ACTION])  # seeded by the frames
    for option in ({"windows_per_frame": 2}, {"changepoint_weight": 30.0}):
        with pytest.raises(ValueError, match="chunks_from_memory=true"):
            PreTrainedConfig.get_choice_class("gc_act")(chunks_from_memory=False, **option)
        # it draws frames of every episode, so a subset asked of LeRobot is refused, with the command that makes it
        with (
            mock.patch.object(sys, "argv", ["lerobot-train", "--dataset.episodes=[0,2]"]),
            pytest.raises(EpisodeSelectionError, match="lerobot-edit-dataset"),
        ):
            make_policy(
                PreTrainedConfig.get_choice_class("gc_act")(device="cpu", push_to_hub=False, **option), ds_meta=meta
            )
    with pytest.raises(RuntimeError, match="chunks_from_memory=false"):  # no dataset_meta: nothing in memory
        get_policy_class("gc_act")(make_config("gc_act")).forward({"index": loaded})


def test_changepoint_weight_draws_the_frames_where_the_action_changes_that_much_more_often(play):
    """changepoint_weight w: a frame whose action differs from the previous one is drawn w times as often as
    another (the chunk form of the play methods' loss weight), measured over many draws; w = 1 keeps
    LeRobot's frames."""
    from plato_lerobot.datasets.frames import read_columns
    from plato_lerobot.policies.common.batching import action_changepoints

    meta = metadata(play)
    columns, offsets = read_columns(play["segmented"], [ACTION])
    changes = action_changepoints(columns[ACTION], offsets)

    def chunks(weight: float):
        config_class = PreTrainedConfig.get_choice_class("gc_act")
        return make_policy(
            config_class(device="cpu", push_to_hub=False, changepoint_weight=weight), ds_meta=meta
        ).chunks

    loaded = np.arange(64)
    assert np.array_equal(chunks(1.0).draw_anchors(loaded, np.random.default_rng(0), 1), loaded)
    weighted = chunks(30.0)
    share = weighted.changepoint_share
    assert 0.01 < share < 0.5  # scripted play holds a waypoint for a stage: few frames change it
    drawn = weighted.draw_anchors(loaded, np.random.default_rng(0), 500)
    assert len(drawn) == 64 * 500
    assert abs(changes[drawn].mean() - 30.0 * share / (30.0 * share + 1.0 - share)) < 0.02


def action_batch(policy_type: str) -> dict:
    length = 20 if policy_type == "gc_act" else 16
    return {ACTION: torch.randn(4, length, 3), "action_is_pad": torch.zeros(4, length, dtype=torch.bool)}


@pytest.mark.parametrize("policy_type", ["plato", "play_gcbc"])
def test_play_methods_state_noise_changes_only_the_chosen_keys(play, policy_type):
    meta = metadata(play)
    config_cls = PreTrainedConfig.get_choice_class(policy_type)

    def policy(**kwargs):
        torch.manual_seed(0)
        return make_policy(config_cls(device="cpu", push_to_hub=False, **kwargs), ds_meta=meta)

    anchors = {"index": torch.arange(8)}
    base = policy()
    plain = policy(state_noise_std=0.0, state_noise_keys=[OBS_STATE, OBS_ENV_STATE, OBS_GOAL])
    base.load_state_dict(plain.state_dict())
    assert torch.equal(base.forward(anchors)[0], plain.forward(anchors)[0])  # 0 changes nothing
    noisy = policy(state_noise_std=0.5, state_noise_keys=[OBS_ENV_STATE])
    noisy.load_state_dict(plain.state_dict())
    assert not torch.equal(noisy.forward(anchors)[0], plain.forward(anchors)[0])
    g = torch.Generator().manual_seed(0)
    windows = Windows(
        torch.randn(64, 20, 5, generator=g),
        torch.randn(64, 20, 8, generator=g),
        torch.randn(64, 8, generator=g),
        torch.randn(64, 20, 3, generator=g),
        torch.zeros(64, 20, dtype=torch.bool),
    )
    out = noisy.noisy(windows, np.random.default_rng(0))
    assert torch.equal(out.robot, windows.robot) and torch.equal(out.goal, windows.goal)
    assert torch.equal(out.action, windows.action)
    assert abs((out.objects - windows.objects).std().item() - 0.5) < 0.05
    with pytest.raises(ValueError, match="state_noise_std"):
        config_cls(state_noise_std=-1.0)


# --- world-side object noise ------------------------------------------------------------------


def test_env_object_noise_perturbs_only_the_observed_object_position_and_angle():
    def rollout(steps: int = 5, **noise):
        env = env_config_class("block2d")(task="push_left", **noise).make_task_env("push_left")
        obs, _ = env.reset(seed=3)
        seen, action = [obs], (env.action_space.low + env.action_space.high) / 2
        for _ in range(steps):
            seen.append(env.step(action)[0])
        env.close()
        return seen

    def object_delta(noisy):
        return np.stack(
            [n[F.ENV_ENVIRONMENT_STATE] - c[F.ENV_ENVIRONMENT_STATE] for c, n in zip(zero, noisy, strict=True)]
        )

    bare = gym.make("plato/Block2D-v0", task="push_left")
    obs, _ = bare.reset(seed=3)
    zero = rollout()
    for key in obs:
        np.testing.assert_array_equal(zero[0][key], obs[key])  # 0: exactly the world's observation
    bare.close()
    noisy = rollout(object_noise_std=3.0)
    for clean, perturbed in zip(zero, noisy, strict=True):
        np.testing.assert_array_equal(clean[F.ENV_AGENT_POS], perturbed[F.ENV_AGENT_POS])
        np.testing.assert_array_equal(clean[F.ENV_GOAL], perturbed[F.ENV_GOAL])
    names = list(WORLDS["block2d"].environment_state_names)
    position, angle = [names.index("x"), names.index("y")], names.index("angle")
    delta = object_delta(noisy)
    assert 1.5 < delta[:, position].std() < 4.5 and noisy[0][F.ENV_ENVIRONMENT_STATE].dtype == np.float32
    others = [i for i in range(len(names)) if i not in position]
    assert np.all(np.abs(delta[:, others]) < 1e-3), "velocities, angle and size stay exact"
    turned = object_delta(rollout(object_angle_noise_std=0.1))
    assert 0.04 < turned[:, angle].std() < 0.2 and np.all(np.abs(np.delete(turned, angle, axis=1)) < 1e-3)
    envs = env_config_class("block2d")(task="push_left", object_noise_std=3.0).create_envs(n_envs=1)
    assert isinstance(envs["push_left"][0].envs[0], ObjectStateNoise)
    envs["push_left"][0].close()
    with pytest.raises(ValueError, match="object_noise_std"):
        env_config_class("block2d")(task="push_left", object_noise_std=-1.0).create_envs(n_envs=1)


# --- lerobot-train + lerobot-eval + the example, tiny -------------------------------------------


def lerobot_train(play, out: Path, policy_type: str, steps: int, *extra: str) -> str:
    return run(
        [
            str(BIN / "lerobot-train"),
            f"--policy.type={policy_type}",
            "--dataset.repo_id=local/segmented",
            f"--dataset.root={play['segmented']}",
            "--policy.device=cpu",
            "--policy.push_to_hub=false",
            "--batch_size=4",
            f"--steps={steps}",
            f"--save_freq={steps}",
            "--log_freq=1",
            "--num_workers=0",
            f"--output_dir={out}",
            "--wandb.enable=false",
            *extra,
        ]
    )


@pytest.fixture(scope="module")
def checkpoints(play) -> dict[str, Path]:
    """gc_act (hindsight goals, with state noise, the ego velocity hidden) and gc_diffusion (dataset goals),
    2 steps each."""
    found = {}
    for policy_type, extra in (
        (
            "gc_act",
            [
                "--policy.state_noise_std=0.05",
                '--policy.masked_policy_inputs=["observation.state.vx","observation.state.vy"]',
            ],
        ),
        ("gc_diffusion", ["--policy.goal_source=dataset"]),
    ):
        out = play["root"] / f"train_{policy_type}"
        log = lerobot_train(play, out, policy_type, 2, *extra)
        assert "step:2 " in log
        found[policy_type] = out / "checkpoints" / "last" / "pretrained_model"
    return found


@pytest.mark.parametrize("policy_type", GC_TYPES)
def test_lerobot_train_then_lerobot_eval(play, checkpoints, policy_type, tmp_path):
    checkpoint = checkpoints[policy_type]
    config = json.loads((checkpoint / "config.json").read_text())
    assert config["type"] == policy_type and config["input_features"][OBS_ENV_STATE]["shape"] == [OBJECTS]
    steps = json.loads((checkpoint / "policy_preprocessor.json").read_text())["steps"]
    masks = [step["config"]["entries"] for step in steps if step.get("registry_name") == "plato_mask_policy_inputs"]
    assert masks == ([{OBS_STATE: [2, 3]}] if policy_type == "gc_act" else [])  # lerobot-eval runs with it
    run(
        [
            str(BIN / "lerobot-eval"),
            f"--policy.path={checkpoint}",
            "--env.type=plato_block2d",
            "--env.task=push_left",
            "--eval.n_episodes=1",
            "--eval.batch_size=1",
            "--eval.use_async_envs=false",
            "--policy.device=cpu",
            "--env.object_noise_std=1.0",
            f"--output_dir={tmp_path / 'eval'}",
        ]
    )
    info = json.loads((tmp_path / "eval" / "eval_info.json").read_text())
    assert info["overall"]["n_episodes"] == 1 and 0.0 <= info["overall"]["pc_success"] <= 100.0


@pytest.mark.slow  # default suite under 15 minutes on 2 cores; `make test-all` runs it
@pytest.mark.parametrize("policy_type", GC_TYPES)
def test_example_script_runs_on_the_checkpoint(checkpoints, policy_type, tmp_path):
    stdout = run(
        [sys.executable, str(REPO / "examples" / "pretrained_plato.py")],
        env={
            "PLATO_CHECKPOINT": str(checkpoints[policy_type]),
            "PLATO_POLICY_TYPE": policy_type,
            "PLATO_TASKS": "push_left",
            "PLATO_EPISODES": "1",
            "PLATO_EXAMPLE_OUT": str(tmp_path),
        },
    )
    assert f"{policy_type}:" in stdout and "push_left    success" in stdout and "no latent plan" in stdout
    assert (tmp_path / "push_left.gif").read_bytes()[:4] == b"GIF8"
    done = subprocess.run(
        [sys.executable, str(REPO / "examples" / "pretrained_plato.py")],
        capture_output=True,
        text=True,
        cwd=REPO,
        env={
            **os.environ,
            "PLATO_CHECKPOINT": str(checkpoints[policy_type]),
            "PLATO_POLICY_TYPE": "plato",
            "PLATO_EXAMPLE_OUT": str(tmp_path),
        },
    )
    assert done.returncode != 0 and f"holds a '{policy_type}' policy" in done.stderr


@pytest.mark.slow  # default suite under 15 minutes on 2 cores; `make test-all` runs it
def test_plain_act_without_goal_is_the_documented_reference(play, tmp_path):
    """docs/training.md's no-goal reference command runs on a segmented Block2D dataset; its network has no goal input."""
    docs = (REPO / "docs" / "training.md").read_text()
    assert "--policy.type=act" in docs and "--policy.type=diffusion" in docs
    out = tmp_path / "act"
    lerobot_train(
        play,
        out,
        "act",
        2,
        "--policy.chunk_size=20",
        "--policy.n_action_steps=10",
        "--policy.dim_model=256",
        "--policy.dim_feedforward=1024",
        "--policy.pretrained_backbone_weights=null",
        '--policy.normalization_mapping={"VISUAL": "MEAN_STD", "STATE": "MEAN_STD", "ENV": "MEAN_STD", '
        '"ACTION": "MEAN_STD"}',
    )
    checkpoint = out / "checkpoints" / "last" / "pretrained_model"
    policy = get_policy_class("act").from_pretrained(checkpoint)
    assert policy.model.encoder_env_state_input_proj.in_features == OBJECTS  # object state only: no goal
    run(
        [
            str(BIN / "lerobot-eval"),
            f"--policy.path={checkpoint}",
            "--env.type=plato_block2d",
            "--env.task=push_left",
            "--eval.n_episodes=1",
            "--eval.batch_size=1",
            "--eval.use_async_envs=false",
            "--policy.device=cpu",
            f"--output_dir={tmp_path / 'eval'}",
        ]
    )


# --- the benchmark ----------------------------------------------------------------------------


def test_benchmark_knows_the_gc_methods_and_keeps_the_play_presets_to_the_play_methods(tmp_path):
    from plato_lerobot.benchmark.presets import METHOD_NAMES, METHODS, PRESETS
    from plato_lerobot.benchmark.runner import Benchmark

    assert {"gc_act", "gc_diffusion"} <= set(METHODS) and METHOD_NAMES["gc_act"] == "GC-ACT"
    assert not {"gc_act", "gc_diffusion"} & set(PRESETS["paper"].methods)
    bench = Benchmark(tmp_path, "block2d", PRESETS["cpu"], quiet=True)
    assert "--policy.optimizer_lr=0.003" in bench.policy_flags("play_gcbc")
    assert "--policy.windows_per_frame=8" in bench.policy_flags("play_gcbc")
    gc_flags = bench.policy_flags("gc_act")  # configs/block2d/gc_act.json's, not the preset's
    assert "--policy.optimizer_lr=0.0001" in gc_flags and "--policy.chunk_size=20" in gc_flags
    assert not any(f == "--policy.optimizer_lr=0.003" or "windows_per_frame" in f for f in gc_flags)


@pytest.mark.slow
def test_smoke_benchmark_with_the_gc_methods(tmp_path):
    """plato-benchmark --methods play_gcbc gc_act gc_diffusion: one table, bar chart and timing table;
    --method-steps gives one method its own budget."""
    out = tmp_path / "smoke"
    stdout = run(
        [
            str(BIN / "plato-benchmark"),
            "--world",
            "block2d",
            "--preset",
            "smoke",
            "--output",
            str(out),
            "--methods",
            "play_gcbc",
            "gc_act",
            "gc_diffusion",
            "--method-steps",
            "gc_act=6",
            "--no-tsne",
        ],
        timeout=3600,
    )
    results = json.loads((out / "results.json").read_text())
    assert [row["method"] for row in results["methods"]] == ["play_gcbc", "gc_act", "gc_diffusion"]
    assert [row["steps"] for row in results["methods"]] == [10, 6, 10]
    for row in results["methods"]:
        assert row["samples_per_s_mean"] > 0 and row["train_s_mean"] > 0
        assert all(cell["n_episodes"] == 2 for cell in row["tasks"].values())
    assert results["methods"][1]["diagnose"] is None  # plato-diagnose is for the play methods
    markdown = (out / "results.md").read_text()
    assert "| GC-ACT (ours) |" in markdown and "| GC-Diffusion |" in markdown and "| GC-ACT |" in stdout
    assert (out / "success_bars.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

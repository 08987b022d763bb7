"""Our policy types against what LeRobot expects of any policy, and the errors at its edges.

* LeRobot 0.6.1's generic policy test (``tests/policies/test_policies.py`` in LeRobot's
  repository, not installed) asserts, per type, that ``get_policy_class`` and
  ``make_policy_config`` agree and that ``PolicyClass.__init__``'s ``config`` annotation is the
  config class (a string under postponed annotations would fail it); configs and policies must
  survive ``save_pretrained`` / ``from_pretrained``.
* A checkpoint run in another world names both worlds, at loading (``lerobot-eval`` builds the
  policy with the env's action) and at the first ``select_action`` (loaded with its own config).
* ``--dataset.episodes`` never reaches the sampler, so lerobot-train refuses it with the
  ``lerobot-edit-dataset`` command that makes the subset.
"""

from __future__ import annotations

import inspect
import json
import shlex
from dataclasses import asdict
from pathlib import Path

import pytest
import torch
from lerobot.configs import FeatureType, PolicyFeature, PreTrainedConfig
from lerobot.envs.factory import make_env_config
from lerobot.policies.factory import get_policy_class, make_policy, make_policy_config

import lerobot_policy_plato  # noqa: F401  (registers the policy and env types, as LeRobot's CLIs do)
from plato_lerobot.features import ACTION, OBS_ENV_STATE, OBS_GOAL, OBS_STATE
from plato_lerobot.policies.common.sampler import EpisodeSelectionError, episode_selection
from plato_lerobot.policies.common.world_layout import WorldLayoutError

from helpers import BIN, REPO, run

POLICY_TYPES = ("plato", "plato_pre", "plato_r", "play_lmp", "play_gcbc")
BLOCK2D_ROBOT = "x, y, vx, vy, grab"
PANDA_ROBOT = "ee_x, ee_y, ee_z"


def block2d_config(policy_type: str, **kwargs) -> PreTrainedConfig:
    """A config with Block2D's feature shapes, as make_policy would fill them in (no dataset needed)."""
    config = make_policy_config(policy_type, device="cpu", push_to_hub=False, **kwargs)
    config.input_features = {
        OBS_STATE: PolicyFeature(FeatureType.STATE, (5,)),
        OBS_ENV_STATE: PolicyFeature(FeatureType.ENV, (8,)),
        OBS_GOAL: PolicyFeature(FeatureType.STATE, (8,)),
    }
    config.output_features = {ACTION: PolicyFeature(FeatureType.ACTION, (3,))}
    return config


# --- LeRobot's generic policy checks ------------------------------------------------------


@pytest.mark.parametrize("policy_type", POLICY_TYPES)
def test_get_policy_and_config_classes(policy_type):
    """What LeRobot's ``test_get_policy_and_config_classes`` asserts, and the annotation exactly."""
    policy_cls = get_policy_class(policy_type)
    config = make_policy_config(policy_type)
    assert policy_cls.name == policy_type and config.type == policy_type
    assert type(config) is policy_cls.config_class is PreTrainedConfig.get_choice_class(policy_type)
    annotation = inspect.signature(policy_cls.__init__).parameters["config"].annotation
    assert annotation is policy_cls.config_class, f"{policy_cls.__name__}.__init__ config annotation: {annotation!r}"
    assert issubclass(config.__class__, annotation)


@pytest.mark.parametrize("policy_type", POLICY_TYPES)
def test_config_save_and_from_pretrained_round_trip(policy_type, tmp_path):
    config = make_policy_config(policy_type, device="cpu", horizon=12, replan_horizon=12, changepoint_weight=3.0)
    config.save_pretrained(tmp_path)
    loaded = PreTrainedConfig.from_pretrained(tmp_path)
    assert type(loaded) is type(config) and json.loads((tmp_path / "config.json").read_text())["type"] == policy_type
    assert asdict(loaded) == asdict(config)


@pytest.mark.parametrize("policy_type", POLICY_TYPES)
def test_policy_save_and_from_pretrained_round_trip(policy_type, tmp_path):
    torch.manual_seed(0)
    policy = get_policy_class(policy_type)(block2d_config(policy_type))
    policy.save_pretrained(tmp_path)
    loaded = get_policy_class(policy_type).from_pretrained(tmp_path)
    assert type(loaded.config) is type(policy.config) and asdict(loaded.config) == asdict(policy.config)
    expected = policy.state_dict()
    assert loaded.state_dict().keys() == expected.keys()
    for key, value in loaded.state_dict().items():
        torch.testing.assert_close(value, expected[key], msg=key)


# --- a tiny trained Block2D checkpoint ------------------------------------------------------


@pytest.fixture(scope="module")
def play(block2d_play, tmp_path_factory) -> dict[str, Path]:
    """4 recorded Block2D episodes, segmented (conftest.py), and PLATO trained on them for 2 steps."""
    root = tmp_path_factory.mktemp("conformance")
    segmented, out = block2d_play["segmented"], root / "train"
    lerobot_train(segmented, out, "--steps=2", "--save_freq=2")
    return {"root": root, "segmented": segmented, "model": out / "checkpoints" / "last" / "pretrained_model"}


def lerobot_train(segmented: Path, out: Path, *extra: str, ok: bool = True, repo_id: str = "local/segmented") -> str:
    return run(
        [
            str(BIN / "lerobot-train"),
            "--policy.type=plato",
            f"--dataset.repo_id={repo_id}",
            f"--dataset.root={segmented}",
            "--policy.device=cpu",
            "--policy.push_to_hub=false",
            "--batch_size=8",
            "--log_freq=1",
            "--num_workers=0",
            f"--output_dir={out}",
            *extra,
        ],
        ok=ok,
    )


def pretrained_config(model: Path) -> PreTrainedConfig:
    """The policy config as lerobot-eval makes it from ``--policy.path``."""
    config = PreTrainedConfig.from_pretrained(model)
    config.pretrained_path = model
    config.device = "cpu"
    return config


def test_the_trained_world_still_loads(play):
    policy = make_policy(pretrained_config(play["model"]), env_cfg=make_env_config("plato_block2d"))
    assert policy.config.robot_names == BLOCK2D_ROBOT.split(", ")


def test_block2d_checkpoint_on_a_block3d_env_names_both_worlds_when_loaded(play):
    """lerobot-eval gives the policy the env's 7-D action: refused before load_state_dict's size mismatch."""
    with pytest.raises(WorldLayoutError) as error:
        make_policy(pretrained_config(play["model"]), env_cfg=make_env_config("plato_block3d_flat"))
    message = str(error.value)
    assert "block2d play" in message and BLOCK2D_ROBOT in message
    assert "block3d_flat" in message and PANDA_ROBOT in message and "a 7-entry action" in message
    assert "--env.type=plato_block2d" in message and "plato-record --world block3d_flat" in message


@pytest.mark.slow  # default suite under 15 minutes on 2 cores; `make test-all` runs it
def test_lerobot_eval_on_another_world_names_both_worlds(play, tmp_path):
    log = run(
        [
            str(BIN / "lerobot-eval"),
            f"--policy.path={play['model']}",
            "--env.type=plato_block3d_flat",
            "--env.task=push_left",
            "--eval.n_episodes=1",
            "--eval.batch_size=1",
            "--policy.device=cpu",
            f"--output_dir={tmp_path / 'eval'}",
        ],
        ok=False,
    )
    assert "WorldLayoutError" in log and "block2d play" in log and "size mismatch" not in log


def test_block2d_checkpoint_in_a_block3d_world_names_both_worlds_at_the_first_action(play):
    import gymnasium as gym
    from lerobot.envs.utils import preprocess_observation

    policy = get_policy_class("plato").from_pretrained(play["model"])
    env = gym.make("plato/Block3D-Flat-v0", task="push_left")
    try:
        obs, _ = env.reset(seed=0)
        batch = preprocess_observation({k: v[None] for k, v in obs.items()})
    finally:
        env.close()
    with pytest.raises(WorldLayoutError, match="layout differs") as error:
        policy.select_action(batch)
    message = str(error.value)
    assert (
        "block2d play" in message and BLOCK2D_ROBOT in message and "block3d_flat" in message and PANDA_ROBOT in message
    )


# --- --dataset.episodes ---------------------------------------------------------------------


@pytest.mark.parametrize(
    "argv, expected",
    [
        ([], None),
        (["--dataset.episodes=[0, 2]"], ("--dataset.episodes", "[0, 2]")),
        (["--dataset.episodes", "[1]"], ("--dataset.episodes", "[1]")),
        (["--dataset.episodes=null"], None),
        (["--dataset.eval_split=0.2"], ("--dataset.eval_split", "0.2")),
        (["--dataset.eval_split=0.0"], None),
        (["--dataset", "data/x"], None),  # plato-diagnose's own --dataset
    ],
)
def test_episode_selection_is_read_from_the_command_line(argv, expected):
    assert episode_selection(argv) == expected


def test_episode_selection_in_a_config_file_unless_the_command_line_clears_it(tmp_path):
    config = tmp_path / "train_config.json"
    config.write_text(json.dumps({"dataset": {"repo_id": "local/x", "episodes": [0, 3], "eval_split": 0.0}}))
    assert episode_selection([f"--config_path={config}"]) == ("--dataset.episodes", "[0, 3]")
    assert episode_selection([f"--config_path={config}", "--dataset.episodes=null"]) is None


@pytest.mark.slow  # default suite under 15 minutes on 2 cores; `make test-all` runs it
def test_lerobot_train_refuses_dataset_episodes_with_the_command_that_makes_the_subset(play, tmp_path):
    log = lerobot_train(play["segmented"], tmp_path / "out", "--steps=2", "--dataset.episodes=[0,2]", ok=False)
    assert EpisodeSelectionError.__name__ in log and "lerobot-edit-dataset" in log
    command = next(line.strip() for line in log.splitlines() if line.strip().startswith("lerobot-edit-dataset "))
    args = shlex.split(command)
    run([str(BIN / args[0]), *args[1:]])  # the advice works: it makes the subset ...
    subset = Path(args[args.index("--new_root") + 1]) / "subset"
    log = lerobot_train(subset, tmp_path / "subset_out", "--steps=1", "--save_freq=1", repo_id="local/segmented_subset")
    info = json.loads((subset / "meta" / "info.json").read_text())
    assert info["total_episodes"] == 2  # ... and PLATO trains on it


def test_every_world_has_a_train_config_per_method_that_lerobot_train_parses():
    """configs/<world>/<method>.json: one per benchmark method; the gc_* ones (LeRobot's configs under
    ours) parse as lerobot-train --config_path (about 1 s each; the play methods' settings reach
    lerobot-train as --policy flags in every benchmark test)."""
    import draccus
    from lerobot.configs.train import TrainPipelineConfig

    from plato_lerobot.benchmark.presets import GC_METHODS, METHODS

    folders = sorted(p for p in (REPO / "configs").iterdir() if p.is_dir())
    assert folders
    for folder in folders:
        assert sorted(p.stem for p in folder.glob("*.json")) == sorted(METHODS), folder
        for method in GC_METHODS:
            config = draccus.parse(
                TrainPipelineConfig, config_path=str(folder / f"{method}.json"), args=["--policy.device=cpu"]
            )
            assert config.policy.type == method and config.steps > 0 and config.batch_size > 0


def test_the_3d_worlds_train_every_play_method_with_the_input_clip():
    """The 3D recipe: --policy.input_clip=10 for every play method (docs/training.md, 'KL spikes in 3D'),
    so the comparison stays fair; Block2D keeps the released training until an ablation of its own shows a gain."""
    from plato_lerobot.benchmark.presets import PLAY_METHODS

    configs = REPO / "configs"
    for world in ("block3d_flat", "block3d_platforms", "mug3d_platforms", "playroom3d"):
        for method in PLAY_METHODS:
            assert json.loads((configs / world / f"{method}.json").read_text())["policy"]["input_clip"] == 10.0
    for method in PLAY_METHODS:
        assert "input_clip" not in json.loads((configs / "block2d" / f"{method}.json").read_text())["policy"]

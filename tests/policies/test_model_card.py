"""The model card of a pushed checkpoint is PLATO's, not LeRobot's generic one.

``push_model_to_hub`` (LeRobot's, called by ``lerobot-train --policy.push_to_hub=true``) runs for
real; only ``HfApi``, the network edge, is replaced by one that keeps the uploaded folder.
"""

from __future__ import annotations

import re
from pathlib import Path
from types import SimpleNamespace

import lerobot.policies.pretrained as lerobot_pretrained
import pytest
import torch
from huggingface_hub import ModelCard
from lerobot.configs import FeatureType, PolicyFeature, PreTrainedConfig
from lerobot.configs.default import DatasetConfig
from lerobot.configs.train import TrainPipelineConfig
from lerobot.datasets import LeRobotDatasetMetadata
from lerobot.envs.configs import EnvConfig
from lerobot.policies.factory import get_policy_class, make_policy, make_pre_post_processors

import lerobot_policy_plato  # noqa: F401  (registers the policy and env types)
from plato_lerobot.datasets import cards
from plato_lerobot.features import ACTION, OBS_ENV_STATE, OBS_GOAL, OBS_STATE
from plato_lerobot.scripts import plato_record, plato_segment
from plato_lerobot.worlds.block2d.env import Block2DEnv
from plato_lerobot.worlds.lerobot_envs import env_config_class

POLICY_TYPES = ("plato", "plato_pre", "plato_r", "play_lmp", "play_gcbc")
TITLES = {
    "plato": "PLATO",
    "plato_pre": "PLATO-PRE",
    "plato_r": "PLATO-R",
    "play_lmp": "Play-LMP",
    "play_gcbc": "Play-GCBC",
}
DATASET = "local/segmented"
POLICY_REPO = "someone/plato_block2d"


class UploadOnlyHub:
    """``HfApi`` at the network edge: create_repo answers, upload_folder keeps the folder's text files."""

    uploaded: dict[str, str] = {}

    def __init__(self, *args, **kwargs):
        pass

    def create_repo(self, repo_id, **kwargs):
        return SimpleNamespace(repo_id=repo_id)

    def upload_folder(self, repo_id, folder_path, **kwargs):
        folder = Path(folder_path)
        UploadOnlyHub.uploaded = {p.relative_to(folder).as_posix(): p.read_text() for p in folder.rglob("*.md")}
        return SimpleNamespace(repo_url=SimpleNamespace(url=f"https://huggingface.co/{repo_id}"))


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A real Block2D recording, segmented, and a PLATO policy built on it as lerobot-train builds it."""
    root = tmp_path_factory.mktemp("model_card")
    plato_record.main(
        [
            "--world",
            "block2d",
            "--episodes",
            "2",
            "--max-episode-steps",
            "60",
            "--root",
            str(root / "raw"),
            "--repo-id",
            "local/raw",
            "--seed",
            "0",
        ]
    )
    plato_segment.main(["--input", str(root / "raw"), "--output", str(root / "segmented"), "--output-repo-id", DATASET])
    meta = LeRobotDatasetMetadata(DATASET, root=root / "segmented")
    config = PreTrainedConfig.get_choice_class("plato")(device="cpu", push_to_hub=True, repo_id=POLICY_REPO)
    cfg = TrainPipelineConfig(
        dataset=DatasetConfig(repo_id=DATASET, root=str(root / "segmented")), policy=config, steps=10, batch_size=4
    )
    torch.manual_seed(0)
    policy = make_policy(config, ds_meta=meta)
    return SimpleNamespace(root=root, meta=meta, cfg=cfg, config=config, policy=policy)


@pytest.fixture(scope="module")
def pushed_card(trained) -> str:
    patch = pytest.MonkeyPatch()
    patch.setattr(lerobot_pretrained, "HfApi", UploadOnlyHub)
    try:
        trained.policy.push_model_to_hub(trained.cfg, dataset_meta=trained.meta)  # what lerobot-train calls
    finally:
        patch.undo()
    return UploadOnlyHub.uploaded["README.md"]


def command(card: str, program: str) -> str:
    """The first ``program ...`` command of the card's bash blocks, continuation lines joined."""
    match = re.search(rf"^{program} .*?(?<!\\)$", card.replace("\\\n", " "), flags=re.MULTILINE)
    assert match, f"no {program} command in the card"
    return " ".join(match.group(0).split())


def test_pushed_card_has_the_paper_the_dataset_and_the_world(pushed_card):
    assert cards.CITATION in pushed_card and "arxiv.org/abs/2203.05630" in pushed_card
    assert "Belkhale" in pushed_card and "CoRL" in pushed_card
    assert f"`{DATASET}`" in pushed_card and "2 episodes, 120 frames at 10 FPS" in pushed_card
    assert "Block2D (`--env.type=plato_block2d`" in pushed_card
    assert "lerobot-rollout" not in pushed_card and "--robot.type" not in pushed_card, "LeRobot's generic card"


def test_pushed_card_metadata_is_valid_yaml(pushed_card):
    data = ModelCard(pushed_card).data.to_dict()  # parses the YAML header; raises on invalid YAML
    assert data["library_name"] == "lerobot" and data["license"] == "apache-2.0" and data["pipeline_tag"] == "robotics"
    assert data["datasets"] == [DATASET] and data["model_name"] == "plato"
    assert {"plato", "block2d", "arxiv:2203.05630"} <= set(data["tags"])


def test_the_eval_command_names_the_trained_world(pushed_card):
    line = command(pushed_card, "lerobot-eval")
    assert f"--policy.path={POLICY_REPO}" in line and "--env.task=all" in line
    env_type = re.search(r"--env\.type=(\S+)", line).group(1)
    assert env_type == "plato_block2d"
    env = EnvConfig.get_choice_class(env_type)(task="all")  # a registered env type, and `all` resolves
    assert "push_left" in env.task_names()
    assert f"--dataset.repo_id={DATASET}" in command(pushed_card, "lerobot-train")
    assert command(pushed_card, "plato-inspect") == f"plato-inspect {POLICY_REPO} --world block2d"  # before loading it


def test_the_python_example_loads_the_checkpoint(trained, pushed_card, tmp_path):
    """The card's Python block, run against the checkpoint saved as lerobot-train saves it."""
    trained.policy.save_pretrained(tmp_path)
    for processor in make_pre_post_processors(trained.config, dataset_stats=trained.meta.stats):
        processor.save_pretrained(tmp_path)
    code = re.search(r"```python\n(.*?)```", pushed_card, flags=re.DOTALL).group(1)
    assert "import lerobot_policy_plato" in code and "PlatoPolicy.from_pretrained" in code
    namespace: dict = {}
    exec(code.replace(POLICY_REPO, str(tmp_path)), namespace)  # noqa: S102
    loaded = namespace["policy"]
    for key, value in trained.policy.state_dict().items():
        torch.testing.assert_close(loaded.state_dict()[key], value, msg=key)
    observation = {OBS_STATE: torch.zeros(5), OBS_ENV_STATE: torch.zeros(8), OBS_GOAL: torch.zeros(8)}
    action = namespace["postprocess"](loaded.select_action(namespace["preprocess"](observation)))
    assert action.shape == (1, 3)


def block2d_config(policy_type: str) -> PreTrainedConfig:
    """A config as training leaves it: Block2D's shapes and feature names, no dataset at hand."""
    config = PreTrainedConfig.get_choice_class(policy_type)(device="cpu", push_to_hub=False)
    config.input_features = {
        OBS_STATE: PolicyFeature(FeatureType.STATE, (5,)),
        OBS_ENV_STATE: PolicyFeature(FeatureType.ENV, (8,)),
        OBS_GOAL: PolicyFeature(FeatureType.STATE, (8,)),
    }
    config.output_features = {ACTION: PolicyFeature(FeatureType.ACTION, (3,))}
    config.robot_names, config.object_names = list(Block2DEnv.AGENT_POS_NAMES), list(Block2DEnv.ENVIRONMENT_STATE_NAMES)
    return config


@pytest.mark.parametrize("policy_type", POLICY_TYPES)
def test_every_play_policy_gets_the_card(policy_type):
    """The world is read from the feature names the checkpoint's config keeps."""
    policy = get_policy_class(policy_type)(block2d_config(policy_type))
    card = str(policy.generate_model_card("user/play", policy_type, None, None))
    assert f"\n# {TITLES[policy_type]} (`{policy_type}`) on Block2D\n" in card
    assert cards.CITATION in card and "--env.type=plato_block2d" in command(card, "lerobot-eval")
    assert f"{type(policy).__name__}.from_pretrained" in card
    assert ModelCard(card).data.to_dict()["datasets"] == ["user/play"]
    assert "| replan every (steps) | 20 |\n| policy GRU reset every (steps) | 20 |" in card  # as released
    policy.config.flush_horizon = 10
    card = str(policy.generate_model_card("user/play", policy_type, None, None))
    assert "| policy GRU reset every (steps) | 10 |" in card


def test_the_training_runs_eval_env_names_the_world(trained):
    """``--env.type`` of the training run (in-training evaluation) is the world the card names."""
    config = block2d_config("plato")
    config.robot_names = config.object_names = None  # nothing else says which world
    cfg = TrainPipelineConfig(
        dataset=DatasetConfig(repo_id=DATASET), policy=config, env=env_config_class("block3d_flat")()
    )
    card = str(get_policy_class("plato")(config).generate_model_card(DATASET, "plato", None, None, cfg=cfg))
    assert "--env.type=plato_block3d_flat" in command(card, "lerobot-eval")

"""The world registry is the one list of worlds: every entry matches its world, and a new world is one entry."""

from __future__ import annotations

import dataclasses
import json
import textwrap
from pathlib import Path

import gymnasium as gym
import pytest
from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata
from lerobot.envs.configs import EnvConfig

import plato_lerobot  # noqa: F401  (registers the gym ids and env types)
from plato_lerobot import features as F
from plato_lerobot.benchmark import presets
from plato_lerobot.play.keyboard_player import KeyboardPlayer
from plato_lerobot.play.primitive import PrimitiveLibrary
from plato_lerobot.scripts import plato_benchmark as benchmark_cli, plato_record, plato_segment
from plato_lerobot.worlds import add_world, registry
from plato_lerobot.worlds.lerobot_envs import ENV_CONFIGS, env_config_class


@pytest.mark.parametrize("name", sorted(registry.WORLDS))
def test_entry_matches_its_world(name):
    spec = registry.world(name)
    env_class = registry.load(spec.entry_point)
    assert name == env_class.WORLD_NAME
    assert tuple(env_class.AGENT_POS_NAMES) == spec.agent_pos_names
    assert tuple(env_class.ENVIRONMENT_STATE_NAMES) == spec.environment_state_names
    assert tuple(env_class.ACTION_NAMES) == spec.action_names
    assert gym.spec(spec.gym_id).entry_point == spec.entry_point
    assert isinstance(registry.primitive_library(name), PrimitiveLibrary)
    assert issubclass(registry.load(spec.keyboard_player), KeyboardPlayer)
    assert spec.dataset_card.is_file() and "{features}" in spec.dataset_card.read_text()
    assert spec.config("plato").is_file() and json.loads(spec.config("plato").read_text())["policy"]["type"] == "plato"
    assert spec.default_task in spec.tasks()
    config = env_config_class(name)()
    assert EnvConfig.get_choice_class(spec.env_type) is type(config) and config.gym_id == spec.gym_id
    assert config.world_kwargs() == {option.name: option.default for option in spec.env_options}
    widths = {key: feature.shape for key, feature in config.features.items()}
    assert widths == {
        "action": (spec.action_dim,),
        "agent_pos": (spec.agent_dim,),
        "environment_state": (spec.object_dim,),
        "goal": (spec.object_dim,),
    }


@pytest.mark.parametrize("name", [name for name, spec in registry.WORLDS.items() if spec.paper])
def test_the_papers_columns_are_the_worlds_tasks(name):
    paper = registry.world(name).paper
    assert list(paper.tasks) == list(registry.world(name).tasks()) and len(paper.titles) == len(paper.tasks)
    assert all(len(values) == len(paper.tasks) for values in paper.methods.values())
    assert all(len(values) == len(paper.tasks) for values in paper.generalisation.values())


def test_segmentation_default_is_the_datasets_world():
    assert registry.max_interaction_length("block2d") == 80
    assert (
        registry.max_interaction_length("block3d_flat") == registry.max_interaction_length("block3d_platforms") == 100
    )
    assert registry.max_interaction_length(None) == registry.max_interaction_length("unknown") == 80
    assert (
        plato_segment.build_parser().parse_args(["--input", "x"]).max_interaction_length is None
    )  # then the dataset's


def test_unknown_world_names_the_known_ones():
    with pytest.raises(ValueError, match="block2d"):
        registry.world("mug3d")
    with pytest.raises(ValueError, match="registered already"):
        registry.register(registry.world("block2d"))


TOY_ENV = '''
from plato_lerobot.worlds.block2d.env import TASKS, Block2DEnv


class ToyEnv(Block2DEnv):
    """Block2D under another name: a world that lives outside the package."""

    WORLD_NAME = "toy2d"
'''
TOY_PRIMITIVES = "from plato_lerobot.worlds.block2d.primitives import KINDS, Scene, feasible_choices, make_primitive\n"


@pytest.fixture
def toy_world(tmp_path, monkeypatch) -> registry.WorldSpec:
    """A world defined here, in a folder of its own on sys.path, added with one registry entry."""
    package = tmp_path / "toy_world"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "env.py").write_text(textwrap.dedent(TOY_ENV))
    (package / "primitives.py").write_text(TOY_PRIMITIVES)
    monkeypatch.syspath_prepend(str(tmp_path))
    spec = dataclasses.replace(
        registry.world("block2d"),
        name="toy2d",
        title="Toy2D",
        gym_id="plato/Toy2D-v0",
        env_class="ToyEnv",
        package="toy_world",
        paper=None,
    )
    add_world(spec)
    yield spec
    del registry.WORLDS[spec.name]
    gym.registry.pop(spec.gym_id)
    EnvConfig._choice_registry.pop(spec.env_type, None)
    ENV_CONFIGS.pop(spec.name, None)


def test_a_new_world_is_one_registry_entry(toy_world, tmp_path):
    """Record, segment, the LeRobot env type and the benchmark's listing all find the toy world from its entry."""
    raw, segmented = tmp_path / "raw", tmp_path / "segmented"
    plato_record.main(
        [
            "--world",
            "toy2d",
            "--episodes",
            "2",
            "--max-episode-steps",
            "80",
            "--repo-id",
            "local/toy",
            "--seed",
            "0",
            "--root",
            str(raw),
        ]
    )
    meta = LeRobotDatasetMetadata("local/toy", root=raw)
    assert meta.robot_type == "toy2d" and meta.total_episodes == 2
    assert meta.features[F.OBS_ENV_STATE]["names"] == list(toy_world.environment_state_names)
    plato_segment.main(["--input", str(raw), "--input-repo-id", "local/toy", "--output", str(segmented)])
    assert F.INTERACTION_INDEX in LeRobotDatasetMetadata("local/toy_segmented", root=segmented).features

    config = env_config_class("toy2d")(task="push_left")
    assert EnvConfig.get_choice_class("plato_toy2d") is type(config) and config.gym_id == "plato/Toy2D-v0"
    assert type(config.make_task_env("push_left").unwrapped).__name__ == "ToyEnv"

    args = benchmark_cli.build_parser().parse_args(["--world", "toy2d", "--preset", "smoke", "--output", "o"])
    assert benchmark_cli.resolve_preset(args) == presets.PRESETS["smoke"]
    assert benchmark_cli.world_tasks("toy2d") == list(toy_world.tasks())
    assert not toy_world.config("plato").is_file(), "a world without configs/ trains with the preset alone"
    assert Path(str(toy_world.dataset_card)).name == "toy2d.md"

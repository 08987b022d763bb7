"""The world registry is the one list of worlds, and every entry matches the world it names."""

from __future__ import annotations

import gymnasium as gym
import pytest
from lerobot.envs.configs import EnvConfig

import plato_lerobot  # noqa: F401  (registers the gym ids and env types)
from plato_lerobot.benchmark import presets
from plato_lerobot.datasets import segment
from plato_lerobot.envs import WORLDS as GYM_IDS
from plato_lerobot.envs import registry
from plato_lerobot.envs.lerobot_envs import env_config_class
from plato_lerobot.play import demonstrator, keyboard
from plato_lerobot.play.keyboard_player import KeyboardPlayer
from plato_lerobot.policies.common import model_card, world_layout

REPO = registry.Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("name", sorted(registry.WORLDS))
def test_entry_matches_its_world(name):
    spec = registry.world(name)
    env_class = registry.load(spec.entry_point)
    assert env_class.WORLD_NAME == name
    assert tuple(env_class.AGENT_POS_NAMES) == spec.agent_pos_names
    assert tuple(env_class.ENVIRONMENT_STATE_NAMES) == spec.environment_state_names
    assert tuple(env_class.ACTION_NAMES) == spec.action_names
    assert gym.spec(spec.gym_id).entry_point == spec.entry_point and GYM_IDS[name] == spec.gym_id
    library = registry.primitive_library(name)
    assert all(hasattr(library, attr) for attr in ("Scene", "feasible_choices", "make_primitive"))
    assert issubclass(registry.load(spec.keyboard_player), KeyboardPlayer)
    assert spec.dataset_card_path.exists() and (REPO / "configs" / spec.configs).is_dir()
    assert spec.default_task in spec.tasks()
    config = env_config_class(name)()
    assert EnvConfig.get_choice_class(spec.env_type) is type(config) and config.gym_id == spec.gym_id
    widths = {key: feature.shape for key, feature in config.features.items()}
    assert widths == {"action": (spec.action_dim,), "agent_pos": (spec.agent_dim,),
                      "environment_state": (spec.object_dim,), "goal": (spec.object_dim,)}
    assert model_card.WORLD_TITLES[name] == spec.title


def test_everything_reads_the_registry():
    assert set(GYM_IDS) == set(demonstrator.PRIMITIVE_LIBRARIES) == set(registry.WORLDS)
    assert [layout.world for layout in world_layout.known_layouts()] == list(registry.WORLDS)
    assert set(presets.WORLDS) <= set(registry.WORLDS)
    for name, entry in presets.WORLDS.items():
        spec = registry.WORLDS[name]
        assert entry == {"env_type": spec.env_type, "module": spec.benchmark_tasks, "configs": spec.configs}
    assert keyboard.make_keyboard_player.__doc__


def test_segmentation_default_is_the_datasets_world():
    assert registry.max_interaction_length("block2d") == 80
    assert registry.max_interaction_length("block3d_flat") == registry.max_interaction_length("block3d_platforms") == 100
    assert registry.max_interaction_length(None) == registry.max_interaction_length("unknown") == 80
    assert segment.build_parser().parse_args(["--input", "x"]).max_interaction_length is None  # then the dataset's


def test_unknown_world_names_the_known_ones():
    with pytest.raises(ValueError, match="block2d"):
        registry.world("mug3d")

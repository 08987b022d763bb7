"""The one registry of worlds: everything the package knows about a world, in one entry (docs/adding_a_world.md).

Every list of worlds in the package reads this: the gymnasium ids (``envs/__init__.py``), the
LeRobot env types and their feature widths (``envs/lerobot_envs.py``), the scripted primitives
(``play/demonstrator.py``), the keyboard players (``play/keyboard.py``), the dataset cards
(``datasets/cards.py``), ``plato-segment``'s default interaction length, the benchmark's worlds
(``benchmark/presets.py``) and the CLIs' ``--world`` choices.

Importing it is cheap: it names modules as strings and imports none of them (no physics engine).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class WorldSpec:
    """One world. ``"module:attribute"`` strings are imported on first use only."""

    name: str  # CLI name (``--world``); LeRobot's robot_type of its datasets
    title: str  # human name
    gym_id: str
    entry_point: str  # "module:Class" of the gymnasium env
    primitives: str  # "module" or "module:attribute": anything with Scene, feasible_choices, make_primitive
    keyboard_player: str  # "module:Class" of its KeyboardPlayer
    env_type: str  # LeRobot env type (``--env.type``)
    env_config: str  # class name of its LeRobot EnvConfig in plato_lerobot.envs.lerobot_envs
    agent_pos_names: tuple[str, ...]  # observation.state
    environment_state_names: tuple[str, ...]  # observation.environment_state (and observation.goal)
    action_names: tuple[str, ...]  # action (the waypoint)
    max_interaction_length: int  # plato-segment: smoothed contact runs longer than this are dropped
    dataset_card: str  # template file in plato_lerobot/dataset_cards/
    configs: str  # folder of configs/ with the paper's training settings per method
    benchmark_tasks: str  # module whose TASKS the benchmark evaluates
    default_task: str  # the LeRobot env config's default --env.task
    length_unit: str  # of its positions: "px" (Block2D) or "m" (the Panda worlds); plato-diagnose reports in it

    @property
    def module(self) -> str:
        """The module that defines the world (and its ``TASKS``)."""
        return self.entry_point.split(":")[0]

    @property
    def agent_dim(self) -> int:
        return len(self.agent_pos_names)

    @property
    def object_dim(self) -> int:
        return len(self.environment_state_names)

    @property
    def action_dim(self) -> int:
        return len(self.action_names)

    @property
    def dataset_card_path(self) -> Path:
        return Path(__file__).resolve().parents[1] / "dataset_cards" / self.dataset_card

    def tasks(self) -> dict:
        """The world's evaluation tasks (imports the world module, not its physics where it can)."""
        return importlib.import_module(self.benchmark_tasks).TASKS


_BLOCK3D_AGENT = (
    "ee_x", "ee_y", "ee_z", "ee_roll", "ee_pitch", "ee_yaw", "ee_vx", "ee_vy", "ee_vz",
    "ee_wx", "ee_wy", "ee_wz", "gripper", "finger_left_contact", "finger_right_contact",
)  # fmt: skip
_BLOCK3D_BOX = ("x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw", "wx", "wy", "wz", "size_x", "size_y", "size_z")
_PLAYROOM_OBJECTS = (*_BLOCK3D_BOX, "drawer_q", "drawer_qd", "cabinet_q", "cabinet_qd")  # block, then the two joints
_BLOCK3D_ACTION = ("target_x", "target_y", "target_z", "target_roll", "target_pitch", "target_yaw", "target_gripper")

WORLDS: dict[str, WorldSpec] = {
    spec.name: spec
    for spec in (
        WorldSpec(
            name="block2d",
            title="Block2D",
            gym_id="plato/Block2D-v0",
            entry_point="plato_lerobot.envs.block2d:Block2DEnv",
            primitives="plato_lerobot.play.block2d_primitives",
            keyboard_player="plato_lerobot.play.keyboard2d:KeyboardPlay",
            env_type="plato_block2d",
            env_config="Block2DEnvConfig",
            agent_pos_names=("x", "y", "vx", "vy", "grab"),
            environment_state_names=("x", "y", "vx", "vy", "angle", "angular_velocity", "width", "height"),
            action_names=("target_x", "target_y", "grab"),
            max_interaction_length=80,
            dataset_card="block2d.md",
            configs="block2d",
            benchmark_tasks="plato_lerobot.envs.block2d",
            default_task="push_left",
            length_unit="px",
        ),
        WorldSpec(
            name="block3d_flat",
            title="Block3D-Flat",
            gym_id="plato/Block3D-Flat-v0",
            entry_point="plato_lerobot.envs.block3d_flat:Block3DFlatEnv",
            primitives="plato_lerobot.play.block3d_primitives:flat",
            keyboard_player="plato_lerobot.play.keyboard3d:KeyboardPlay3D",
            env_type="plato_block3d_flat",
            env_config="Block3DFlatEnvConfig",
            agent_pos_names=_BLOCK3D_AGENT,
            environment_state_names=_BLOCK3D_BOX,
            action_names=_BLOCK3D_ACTION,
            max_interaction_length=100,
            dataset_card="block3d_flat.md",
            configs="block3d_flat",
            benchmark_tasks="plato_lerobot.envs.block3d_flat",
            default_task="push_left",
            length_unit="m",
        ),
        WorldSpec(
            name="block3d_platforms",
            title="Block3D-Platforms",
            gym_id="plato/Block3D-Platforms-v0",
            entry_point="plato_lerobot.envs.block3d_platforms:Block3DPlatformsEnv",
            primitives="plato_lerobot.play.block3d_primitives:platforms",
            keyboard_player="plato_lerobot.play.keyboard3d:KeyboardPlay3D",
            env_type="plato_block3d_platforms",
            env_config="Block3DPlatformsEnvConfig",
            agent_pos_names=_BLOCK3D_AGENT,
            environment_state_names=_BLOCK3D_BOX,
            action_names=_BLOCK3D_ACTION,
            max_interaction_length=100,
            dataset_card="block3d_platforms.md",
            configs="block3d_platforms",
            benchmark_tasks="plato_lerobot.envs.block3d_platforms",
            default_task="lift_forward",
            length_unit="m",
        ),
        WorldSpec(
            name="mug3d_platforms",
            title="Mug3D-Platforms",
            gym_id="plato/Mug3D-Platforms-v0",
            entry_point="plato_lerobot.envs.mug3d_platforms:Mug3DPlatformsEnv",
            primitives="plato_lerobot.play.mug3d_primitives",
            keyboard_player="plato_lerobot.play.keyboard3d:KeyboardPlay3D",
            env_type="plato_mug3d_platforms",
            env_config="Mug3DPlatformsEnvConfig",
            agent_pos_names=_BLOCK3D_AGENT,
            environment_state_names=_BLOCK3D_BOX,  # the mug's size entries hold its scale s three times (released)
            action_names=_BLOCK3D_ACTION,
            max_interaction_length=100,
            dataset_card="mug3d_platforms.md",
            configs="mug3d_platforms",
            benchmark_tasks="plato_lerobot.envs.mug3d_platforms",
            default_task="push_left",
            length_unit="m",
        ),
        WorldSpec(
            name="playroom3d",
            title="Playroom3D",
            gym_id="plato/Playroom3D-v0",
            entry_point="plato_lerobot.envs.playroom3d:Playroom3DEnv",
            primitives="plato_lerobot.play.playroom3d_primitives:library",
            keyboard_player="plato_lerobot.play.keyboard3d:KeyboardPlay3D",
            env_type="plato_playroom3d",
            env_config="Playroom3DEnvConfig",
            agent_pos_names=_BLOCK3D_AGENT,
            environment_state_names=_PLAYROOM_OBJECTS,
            action_names=_BLOCK3D_ACTION,
            max_interaction_length=100,
            dataset_card="playroom3d.md",
            configs="playroom3d",
            benchmark_tasks="plato_lerobot.envs.playroom3d",
            default_task="drawer_open",
            length_unit="m",
        ),
    )
}
DEFAULT_MAX_INTERACTION_LENGTH = 80  # a dataset of no known world (the 2D value)


def world(name: str) -> WorldSpec:
    """The registry entry of ``name``; a ValueError naming the known worlds otherwise."""
    if name not in WORLDS:
        raise ValueError(f"Unknown world {name!r}; choose one of {sorted(WORLDS)}.")
    return WORLDS[name]


def load(reference: str):
    """Import ``"module"`` or ``"module:attribute"``."""
    module, _, attribute = reference.partition(":")
    loaded = importlib.import_module(module)
    return getattr(loaded, attribute) if attribute else loaded


def primitive_library(name: str):
    """The scripted primitives of world ``name``, importing only that world's library."""
    if name not in WORLDS:
        raise ValueError(f"No scripted primitives for world {name!r}; known: {sorted(WORLDS)}.")
    return load(WORLDS[name].primitives)


def max_interaction_length(name: str | None) -> int:
    """plato-segment's default for a dataset of world ``name`` (its ``robot_type``)."""
    spec = WORLDS.get(name or "")
    return spec.max_interaction_length if spec else DEFAULT_MAX_INTERACTION_LENGTH

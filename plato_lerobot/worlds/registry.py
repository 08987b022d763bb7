"""The one registry of worlds: what cannot be derived about a world, in one entry (docs/adding_a_world.md).

A world is its folder, ``plato_lerobot/worlds/<name>/`` (``env.py`` with the env class and its
``TASKS``, ``primitives.py`` with its scripted primitives), one entry here, its training configs
``configs/<name>/`` and its dataset card ``dataset_cards/<name>.md``. Everything else is derived from
the entry: the LeRobot env type ``plato_<name>`` and its ``EnvConfig`` (``worlds/lerobot_envs.py``),
the gymnasium registration (``worlds/__init__.py``), the primitives the demonstrator chains, the
configs and card the CLIs use, the benchmark's worlds, tasks, paper numbers and budgets.

Importing it is cheap: it names modules as strings and imports none of them (no physics engine).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from importlib.resources import files
from importlib.resources.abc import Traversable
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from plato_lerobot.play.primitive import PrimitiveLibrary

WORLDS_PACKAGE = "plato_lerobot.worlds"


@dataclass(frozen=True)
class EnvOption:
    """A world constructor argument that LeRobot's env config exposes (``--env.<name>=...``)."""

    name: str
    default: bool | str | float | int
    doc: str


@dataclass(frozen=True)
class PaperTable:
    """The paper's success rates for a world (appendix D.1), % mean (std-err) over 3 seeds, per method and task."""

    source: str
    tasks: tuple[str, ...]  # task columns, in our task names
    titles: tuple[str, ...]  # the paper's column titles
    methods: dict[str, tuple[tuple[float, float], ...]]
    generalisation: dict[str, tuple[float, ...]] = field(default_factory=dict)  # extra one-seed rows, no std-err

    def value(self, method: str, task: str) -> tuple[float, float] | None:
        if method not in self.methods or task not in self.tasks:
            return None
        return self.methods[method][self.tasks.index(task)]

    def title(self, task: str) -> str:
        return self.titles[self.tasks.index(task)] if task in self.tasks else task


@dataclass(frozen=True)
class WorldSpec:
    """One world. ``"module:attribute"`` strings are imported on first use only."""

    name: str  # CLI name (``--world``); LeRobot's robot_type of its datasets
    title: str  # human name
    gym_id: str
    env_class: str  # the gymnasium env class in ``<package>.env``
    keyboard_player: str  # "module:Class" of its KeyboardPlayer
    agent_pos_names: tuple[str, ...]  # observation.state
    environment_state_names: tuple[str, ...]  # observation.environment_state (and observation.goal)
    action_names: tuple[str, ...]  # action (the waypoint)
    max_interaction_length: int  # plato-segment: smoothed contact runs longer than this are dropped
    default_task: str  # the LeRobot env config's default --env.task
    length_unit: str  # of its positions: "px" (Block2D) or "m" (the Panda worlds); plato-diagnose reports in it
    env_options: tuple[EnvOption, ...] = ()
    paper: PaperTable | None = None
    # Benchmark budgets this world needs beyond a preset: preset name -> Preset field overrides.
    budgets: dict[str, dict] = field(default_factory=dict)
    package: str = ""  # the world's folder as a package; default plato_lerobot.worlds.<name>

    @property
    def module(self) -> str:
        """The module that defines the world and its ``TASKS``."""
        return f"{self.package or f'{WORLDS_PACKAGE}.{self.name}'}.env"

    @property
    def entry_point(self) -> str:
        return f"{self.module}:{self.env_class}"

    @property
    def primitives(self) -> str:
        """The module of its scripted primitives: ``Scene``, ``feasible_choices``, ``make_primitive``, ``KINDS``."""
        return f"{self.package or f'{WORLDS_PACKAGE}.{self.name}'}.primitives"

    @property
    def env_type(self) -> str:
        """LeRobot env type (``--env.type``)."""
        return f"plato_{self.name}"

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
    def configs(self) -> Traversable:
        """Its folder of training configs, one ``<method>.json`` per method (``configs/<name>/``)."""
        return files("plato_lerobot.configs") / self.name

    def config(self, method: str) -> Traversable:
        return self.configs / f"{method}.json"

    @property
    def dataset_card(self) -> Traversable:
        """Its dataset card template (``dataset_cards/<name>.md``)."""
        return files("plato_lerobot.dataset_cards") / f"{self.name}.md"

    def tasks(self) -> dict:
        """The world's evaluation tasks (imports the world module, not its physics where it can)."""
        return importlib.import_module(self.module).TASKS


_BLOCK3D_AGENT = (
    "ee_x", "ee_y", "ee_z", "ee_roll", "ee_pitch", "ee_yaw", "ee_vx", "ee_vy", "ee_vz",
    "ee_wx", "ee_wy", "ee_wz", "gripper", "finger_left_contact", "finger_right_contact",
)  # fmt: skip
_BLOCK3D_BOX = ("x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw", "wx", "wy", "wz", "size_x", "size_y", "size_z")
_PLAYROOM_OBJECTS = (*_BLOCK3D_BOX, "drawer_q", "drawer_qd", "cabinet_q", "cabinet_qd")  # block, then the two joints
_BLOCK3D_ACTION = ("target_x", "target_y", "target_z", "target_roll", "target_pitch", "target_yaw", "target_gripper")
_PANDA_KEYBOARD = f"{WORLDS_PACKAGE}.panda.keyboard:KeyboardPlay3D"
_FIXED_MASS = EnvOption("fixed_mass", False, "every object at its mean mass instead of a random one")
# A 3D evaluation episode costs about 5 s of pybullet against 0.2 s in Block2D (docs/results/block2d_cpu.md,
# eval time per seed), so the 3D cpu preset evaluates 10 episodes per task and seed (30 per task and method
# over the 3 seeds) to fit about 3 hours of 2 cores; training keeps Block2D's 3,000 x 16 x 8 windows at lr 3e-3.
# Measured with --jobs 2, one seed of the three: Block3D-Platforms 68 min; Mug3D-Platforms and Playroom3D,
# whose released hidden size is 256 (a PLATO step 1.35-1.45 s on one core against 0.79 s), 118-122 min.
_PANDA_BUDGETS = {
    "cpu": {"episodes_per_task": 10, "diagnose_episodes": 3,
            "description": "3 methods x 3 seeds, 10 episodes per task and seed, about 3-4 h on 2 cores "
                           "with --jobs 2; resumable, run it in the background"},
}  # fmt: skip
_WIDE_PANDA_BUDGETS = {
    "cpu": {**_PANDA_BUDGETS["cpu"],
            "description": "3 methods x 3 seeds, 10 episodes per task and seed, about 6 h on 2 cores "
                           "with --jobs 2 (hidden size 256); resumable, run it in the background"},
}  # fmt: skip

WORLDS: dict[str, WorldSpec] = {}


def register(spec: WorldSpec) -> WorldSpec:
    """Add a world to the registry (the package's own worlds below; a test's toy world)."""
    if spec.name in WORLDS:
        raise ValueError(f"World {spec.name!r} is registered already.")
    WORLDS[spec.name] = spec
    return spec


register(
    WorldSpec(
        name="block2d",
        title="Block2D",
        gym_id="plato/Block2D-v0",
        env_class="Block2DEnv",
        keyboard_player=f"{WORLDS_PACKAGE}.block2d.keyboard:KeyboardPlay",
        agent_pos_names=("x", "y", "vx", "vy", "grab"),
        environment_state_names=("x", "y", "vx", "vy", "angle", "angular_velocity", "width", "height"),
        action_names=("target_x", "target_y", "grab"),
        max_interaction_length=80,
        default_task="push_left",
        length_unit="px",
        env_options=(_FIXED_MASS,),
        paper=PaperTable(
            source="PLATO (CoRL 2022), appendix D.1, Block2D success rates, scripted play",
            tasks=("push_left", "push_right", "pull_left", "pull_right", "lift", "tip", "side_rotate"),
            titles=("Push-L", "Push-R", "Pull-L", "Pull-R", "Lift", "Tip", "Side-Rot"),
            methods={
                "play_gcbc": (
                    (74.4, 4.4),
                    (84.5, 2.9),
                    (30.0, 4.8),
                    (18.6, 3.4),
                    (47.8, 2.6),
                    (72.8, 3.8),
                    (37.3, 1.0),
                ),
                "play_lmp": ((87.5, 1.5), (89.9, 1.0), (36.5, 8.5), (17.9, 4.0), (42.0, 2.6), (81.0, 2.0), (29.0, 2.7)),
                "plato_r": ((83.9, 4.0), (86.6, 6.12), (25.4, 4.5), (38.1, 0.5), (50.2, 4.0), (79.4, 2.6), (44.2, 2.7)),
                "plato_pre": (
                    (95.9, 1.9),
                    (95.7, 1.0),
                    (66.0, 11.9),
                    (67.1, 7.4),
                    (80.9, 7.1),
                    (84.3, 1.6),
                    (59.0, 0.9),
                ),
                "plato": ((99.1, 0.5), (98.8, 1.2), (69.0, 3.8), (81.4, 3.0), (71.5, 2.3), (86.9, 3.6), (73.8, 1.0)),
            },
        ),
    )
)
register(
    WorldSpec(
        name="block3d_flat",
        title="Block3D-Flat",
        gym_id="plato/Block3D-Flat-v0",
        env_class="Block3DFlatEnv",
        keyboard_player=_PANDA_KEYBOARD,
        agent_pos_names=_BLOCK3D_AGENT,
        environment_state_names=_BLOCK3D_BOX,
        action_names=_BLOCK3D_ACTION,
        max_interaction_length=100,
        default_task="push_left",
        length_unit="m",
        env_options=(_FIXED_MASS,),
        paper=PaperTable(
            source="PLATO (CoRL 2022), appendix D.1, Block3D-Flat success rates",
            tasks=("push_forward", "push_left", "push_backward", "push_right", "rotate_pos", "rotate_neg"),
            titles=("Push-F", "Push-L", "Push-B", "Push-R", "Rot(+)", "Rot(-)"),
            methods={
                "play_gcbc": ((71.3, 3.0), (65.7, 10.0), (57.5, 11.2), (50.1, 7.8), (53.7, 2.6), (42.4, 1.9)),
                "play_lmp": ((68.0, 4.5), (63.0, 4.4), (50.6, 2.3), (28.0, 9.0), (39.6, 3.2), (40.7, 3.4)),
                "plato": ((77.4, 4.3), (89.4, 5.5), (74.0, 4.7), (84.0, 5.0), (83.3, 4.4), (78.6, 6.7)),
            },
        ),
        budgets=_PANDA_BUDGETS,
    )
)
register(
    WorldSpec(
        name="block3d_platforms",
        title="Block3D-Platforms",
        gym_id="plato/Block3D-Platforms-v0",
        env_class="Block3DPlatformsEnv",
        keyboard_player=_PANDA_KEYBOARD,
        agent_pos_names=_BLOCK3D_AGENT,
        environment_state_names=_BLOCK3D_BOX,
        action_names=_BLOCK3D_ACTION,
        max_interaction_length=100,
        default_task="lift_forward",
        length_unit="m",
        env_options=(_FIXED_MASS,),
        paper=PaperTable(
            source="PLATO (CoRL 2022), appendix D.1, Block3D-Platforms success rates",
            tasks=(
                "push_forward",
                "push_left",
                "push_backward",
                "push_right",
                "lift_forward",
                "lift_left",
                "lift_backward",
                "lift_right",
            ),
            titles=("Push-F", "Push-L", "Push-B", "Push-R", "Lift-F", "Lift-L", "Lift-B", "Lift-R"),
            methods={
                "play_gcbc": (
                    (95.5, 1.5),
                    (69.7, 10.4),
                    (81.8, 6.7),
                    (83.4, 5.6),
                    (18.2, 10.0),
                    (40.8, 11.4),
                    (31.9, 2.3),
                    (24.6, 9.8),
                ),
                "play_lmp": (
                    (84.7, 7.3),
                    (85.3, 3.4),
                    (90.0, 2.9),
                    (91.2, 2.6),
                    (47.2, 5.6),
                    (55.1, 4.6),
                    (48.6, 10.9),
                    (51.8, 13.6),
                ),
                "plato": (
                    (98.3, 0.4),
                    (97.2, 1.4),
                    (97.8, 2.2),
                    (99.7, 0.3),
                    (75.6, 1.9),
                    (94.0, 2.0),
                    (81.0, 1.1),
                    (92.8, 1.7),
                ),
            },
        ),
        budgets=_PANDA_BUDGETS,
    )
)
register(
    WorldSpec(
        name="mug3d_platforms",
        title="Mug3D-Platforms",
        gym_id="plato/Mug3D-Platforms-v0",
        env_class="Mug3DPlatformsEnv",
        keyboard_player=_PANDA_KEYBOARD,
        agent_pos_names=_BLOCK3D_AGENT,
        environment_state_names=_BLOCK3D_BOX,  # the mug's size entries hold its scale s three times (released)
        action_names=_BLOCK3D_ACTION,
        max_interaction_length=100,
        default_task="push_left",
        length_unit="m",
        env_options=(
            _FIXED_MASS,
            EnvOption(
                "yaw_range",
                "full",
                "``full``: initial mug yaw in [-pi, pi), the paper's main table and (S+); "
                "``subset``: [-pi/4, pi/4], the paper's (S) cut",
            ),
        ),
        # Its second block (one seed each, no std-err): trained on the (S) 90-degree yaw cut, tested on it (S)
        # and on the full range (S+); env option yaw_range = "subset" / "full".
        paper=PaperTable(
            source="PLATO (CoRL 2022), appendix D.1, Mug3D-Platform success rates (first block: full yaw range)",
            tasks=(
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
            ),
            titles=("Push-F", "Push-L", "Push-B", "Push-R", "Rot(+)", "Rot(-)", "Lift-F", "Lift-L", "Lift-B", "Lift-R"),
            methods={
                "play_gcbc": (
                    (83.7, 1.3),
                    (91.3, 1.5),
                    (86.3, 5.4),
                    (93.0, 2.5),
                    (78.7, 5.8),
                    (81.0, 0.6),
                    (11.1, 6.4),
                    (27.7, 2.7),
                    (4.4, 2.5),
                    (20.6, 1.3),
                ),
                "play_lmp": (
                    (85.0, 2.6),
                    (87.6, 3.8),
                    (89.9, 0.6),
                    (90.6, 3.1),
                    (51.3, 5.2),
                    (63.3, 3.2),
                    (59.3, 5.8),
                    (74.3, 4.7),
                    (51.7, 6.6),
                    (64.8, 5.3),
                ),
                "plato": (
                    (94.7, 0.9),
                    (92.0, 2.1),
                    (97.2, 1.0),
                    (98.7, 0.7),
                    (81.3, 2.5),
                    (86.3, 6.1),
                    (81.7, 0.3),
                    (84.3, 3.0),
                    (76.7, 10.0),
                    (85.2, 3.6),
                ),
            },
            generalisation={
                "play_lmp (S)": (100, 100, 92.7, 100, 84.8, 85.5, 67.6, 70.9, 70.1, 87.7),
                "plato (S)": (100, 100, 97.4, 100, 100, 100, 92.3, 90.2, 82.4, 85.6),
                "play_lmp (S+)": (66.8, 76.0, 75.8, 64.6, 62.5, 87.1, 47.3, 44.8, 35.3, 34.9),
                "plato (S+)": (88.3, 87.1, 77.4, 90.9, 87.4, 86.7, 64.4, 71.0, 52.4, 72.3),
            },
        ),
        budgets=_WIDE_PANDA_BUDGETS,
    )
)
register(
    WorldSpec(
        name="playroom3d",
        title="Playroom3D",
        gym_id="plato/Playroom3D-v0",
        env_class="Playroom3DEnv",
        keyboard_player=_PANDA_KEYBOARD,
        agent_pos_names=_BLOCK3D_AGENT,
        environment_state_names=_PLAYROOM_OBJECTS,
        action_names=_BLOCK3D_ACTION,
        max_interaction_length=100,
        default_task="drawer_open",
        length_unit="m",
        env_options=(_FIXED_MASS,),
        # PLATO Cab-C: the paper prints its std-err as "6/9" (docs/reference.md, "Paper results").
        paper=PaperTable(
            source="PLATO (CoRL 2022), appendix D.1, Playroom3D success rates",
            tasks=(
                "push_left",
                "push_right",
                "cabinet_open",
                "cabinet_close",
                "drawer_open",
                "drawer_close",
                "to_cabinet",
                "to_drawer",
                "from_cabinet",
                "from_drawer",
            ),
            titles=("Push-L", "Push-R", "Cab-O", "Cab-C", "Dr-O", "Dr-C", "To-Cab", "To-Dr", "Fr-Cab", "Fr-Dr"),
            methods={
                "play_gcbc": (
                    (29.1, 3.5),
                    (52.9, 4.0),
                    (47.7, 21.4),
                    (1.2, 1.2),
                    (86.7, 6.4),
                    (22.5, 11.0),
                    (52.2, 12.0),
                    (60.6, 10.0),
                    (6.3, 4.1),
                    (3.7, 0.3),
                ),
                "play_lmp": (
                    (25.5, 2.5),
                    (60.3, 10.5),
                    (61.2, 8.3),
                    (0.0, 0.0),
                    (65.3, 13.0),
                    (27.2, 13.0),
                    (34.7, 6.2),
                    (45.5, 7.1),
                    (1.0, 1.0),
                    (19.7, 6.5),
                ),
                "plato": (
                    (76.3, 15.0),
                    (66.7, 15.0),
                    (100.0, 0.0),
                    (78.7, 6.9),
                    (100.0, 0.0),
                    (100.0, 0.0),
                    (77.3, 3.7),
                    (60.4, 2.0),
                    (11.7, 1.8),
                    (58.3, 3.5),
                ),
            },
        ),
        budgets=_WIDE_PANDA_BUDGETS,
    )
)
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


def primitive_library(name: str) -> PrimitiveLibrary:
    """The scripted primitives of world ``name``, importing only that world's library."""
    return load(world(name).primitives)


def max_interaction_length(name: str | None) -> int:
    """plato-segment's default for a dataset of world ``name`` (its ``robot_type``)."""
    spec = WORLDS.get(name or "")
    return spec.max_interaction_length if spec else DEFAULT_MAX_INTERACTION_LENGTH

"""A checkpoint run in another world than it was trained in: errors that name both worlds.

A policy's tensors fit the feature widths of the play it was trained on. ``lerobot-eval`` builds
the policy with the *env's* action feature (LeRobot's ``make_policy`` takes ``output_features``
from the env config), so a Block2D checkpoint (3-D action) on a Block3D world (7-D) stops inside
``load_state_dict`` with "size mismatch for policy.head.2.weight"; loaded with its own config it
stops at the first ``select_action`` on the observation widths. Both errors name tensors. Here
the trained layout comes from the feature names training copies into ``config.json``
(``robot_names`` / ``object_names`` / ``goal_names``) and the env's from the world whose widths
match, so the message says which world each side is and what to run instead.
"""

import json
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from plato_lerobot.features import ACTION, OBS_ENV_STATE, OBS_GOAL, OBS_STATE


class WorldLayoutError(ValueError):
    """The checkpoint was trained on play of another layout than the world it is run in."""


@dataclass(frozen=True)
class WorldLayout:
    """The feature names of one world's play (what ``plato-record --world <world>`` writes)."""

    world: str
    robot_names: tuple[str, ...]
    object_names: tuple[str, ...]
    action_names: tuple[str, ...]

    @property
    def widths(self) -> dict[str, int]:
        return {
            OBS_STATE: len(self.robot_names),
            OBS_ENV_STATE: len(self.object_names),
            OBS_GOAL: len(self.object_names),
        }

    def describe(self) -> str:
        return (
            f"{OBS_STATE} [{', '.join(self.robot_names)}], {OBS_ENV_STATE} and {OBS_GOAL} "
            f"[{', '.join(self.object_names)}], {ACTION} [{', '.join(self.action_names)}]"
        )


def known_layouts() -> list[WorldLayout]:
    """Every world's layout, read from the world registry (no world is imported)."""
    from plato_lerobot.worlds.registry import WORLDS

    return [
        WorldLayout(name, spec.agent_pos_names, spec.environment_state_names, spec.action_names)
        for name, spec in WORLDS.items()
    ]


def trained_layout(config) -> WorldLayout | None:
    """The world whose play has the trained dataset's feature names (None: unnamed or another world)."""
    names = (tuple(config.robot_names or ()), tuple(config.object_names or ()))
    return next((layout for layout in known_layouts() if (layout.robot_names, layout.object_names) == names), None)


def describe_trained(config, action_dim: int | None) -> str:
    """The trained side: a world's name if the names are one world's, else the names or widths themselves."""
    layout = trained_layout(config)
    if layout is not None:
        return f"{layout.world} play ({layout.describe()})"
    if config.robot_names and config.object_names:
        action = f", a {action_dim}-entry {ACTION}" if action_dim else ""
        return (
            f"a dataset with {OBS_STATE} [{', '.join(config.robot_names)}], {OBS_ENV_STATE} "
            f"[{', '.join(config.object_names)}]{action}"
        )
    widths = {OBS_STATE: config.robot_dim, OBS_ENV_STATE: config.object_dim, OBS_GOAL: config.goal_dim}
    return f"a dataset with widths {widths}" + (f", a {action_dim}-entry {ACTION}" if action_dim else "")


def describe_env(layouts: list[WorldLayout], what: str) -> str:
    """The env side: what was seen of it (widths or action) and the worlds that have that layout."""
    if not layouts:
        return f"{what}, which no PLATO world has"
    worlds = " / ".join(layout.world for layout in layouts)
    return f"{what}, as in {worlds} play ({layouts[0].describe()})"


def advice(config, env_layouts: list[WorldLayout]) -> str:
    """The two ways out: the trained world's env type, or play recorded in the env's world."""
    layout = trained_layout(config)
    run_in = f"Evaluate it with --env.type=plato_{layout.world}" if layout else "Run it in the world it was trained in"
    record = f"plato-record --world {env_layouts[0].world}" if env_layouts else "plato-record"
    return f"{run_in}, or train a policy on play of the env's world ({record}, then plato-segment)."


def mismatch_message(config, env_layouts: list[WorldLayout], env_what: str, action_dim: int | None = None) -> str:
    return (
        f"the world's layout differs from the dataset the policy was trained on: the checkpoint was trained on "
        f"{describe_trained(config, action_dim)}, but the env has {describe_env(env_layouts, env_what)}. "
        f"{advice(config, env_layouts)}"
    )


def widths_mismatch(config, widths: dict[str, int]) -> WorldLayoutError:
    """For the first ``select_action``: the observation widths are not the trained ones."""
    layouts = [layout for layout in known_layouts() if layout.widths == widths]
    return WorldLayoutError(mismatch_message(config, layouts, f"observation widths {widths}"))


def checkpoint_action_dim(model_file: str | Path) -> int | None:
    """The action width in the ``config.json`` saved next to ``model.safetensors`` (None if absent)."""
    path = Path(model_file).with_name("config.json")
    if not path.is_file():
        return None
    shape = json.loads(path.read_text()).get("output_features", {}).get(ACTION, {}).get("shape")
    return int(shape[0]) if shape else None


def action_mismatch(config, trained_dim: int, env_dim: int) -> WorldLayoutError:
    """For loading: the env's action (LeRobot builds the policy with it) is not the trained one."""
    layouts = [layout for layout in known_layouts() if len(layout.action_names) == env_dim]
    return WorldLayoutError(mismatch_message(config, layouts, f"a {env_dim}-entry {ACTION}", trained_dim))


class WorldLayoutCheck:
    """Mixed into every play policy class (before ``PlayPolicy``): both checks name the worlds."""

    @classmethod
    def _load_as_safetensor(cls, model, model_file: str, map_location: str, strict: bool):
        trained_dim = checkpoint_action_dim(model_file)
        if trained_dim is not None and trained_dim != model.config.action_dim:
            raise action_mismatch(model.config, trained_dim, model.config.action_dim)
        return super()._load_as_safetensor(model, model_file, map_location, strict)

    def _check_widths(self, values) -> None:
        widths = {key: int(value.shape[-1]) for key, value in values.items()}
        trained = {
            OBS_STATE: self.config.robot_dim,
            OBS_ENV_STATE: self.config.object_dim,
            OBS_GOAL: self.config.goal_dim,
        }
        if any(widths[key] != trained[key] for key in widths):
            raise widths_mismatch(self.config, widths)
        super()._check_widths(values)


def training_env_type(argv: Sequence[str] | None = None) -> str | None:
    """The ``--env.type`` lerobot-train evaluates in: the command line's, else its ``--config_path`` file's."""
    from lerobot.configs.parser import parse_arg

    from plato_lerobot.policies.common.sampler import config_file_section

    args = sys.argv[1:] if argv is None else list(argv)
    return parse_arg("env.type", args) or config_file_section(parse_arg("config_path", args), "env").get("type")


def dataset_has_layout(features: dict, layout: WorldLayout) -> bool:
    """Whether a dataset's features are ``layout``'s play: by feature names where recorded, else by widths."""
    robot, objects = features[OBS_STATE].get("names"), features[OBS_ENV_STATE].get("names")
    if robot and objects:
        return (tuple(robot), tuple(objects)) == (layout.robot_names, layout.object_names)
    return (features[OBS_STATE]["shape"][0], features[OBS_ENV_STATE]["shape"][0]) == (
        len(layout.robot_names),
        len(layout.object_names),
    )


def check_training_env(dataset_meta, argv: Sequence[str] | None = None) -> None:
    """When training starts: the world lerobot-train evaluates in (``--env.type=plato_<world>``) is the
    dataset's. Block3D play trained with ``configs/block2d/plato.json`` trained to the end, then failed at
    the first evaluation with "size of tensor a (5) must match (15)"."""
    env_type = training_env_type(argv)
    world = env_type.removeprefix("plato_") if env_type and env_type.startswith("plato_") else None
    env_layout = next((layout for layout in known_layouts() if layout.world == world), None)
    if env_layout is None or dataset_has_layout(dataset_meta.features, env_layout):
        return
    played = [layout for layout in known_layouts() if dataset_has_layout(dataset_meta.features, layout)]
    what = f"{played[0].world} play" if played else "play of no PLATO world"
    fix = (
        f"train with --env.type=plato_{played[0].world} (configs/{played[0].world}/<method>.json)"
        if played
        else "drop --env.type (no evaluation during training)"
    )
    raise WorldLayoutError(
        f"lerobot-train would evaluate in {env_type} ({env_layout.describe()}), but the dataset "
        f"{dataset_meta.repo_id} is {what}: the first evaluation would fail on the observation widths. {fix}."
    )

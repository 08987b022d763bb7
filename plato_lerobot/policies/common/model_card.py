"""The model card of a PLATO / Play-LMP / Play-GCBC checkpoint (``--policy.push_to_hub``).

LeRobot's ``PreTrainedPolicy.push_model_to_hub`` writes ``README.md`` from
``self.generate_model_card(...)``, whose generic template has no paper and suggests
``lerobot-rollout --robot.type=<robot_type>``, which fails for a simulated world.
:class:`~plato_lerobot.policies.common.policy.PlayPolicy` overrides ``generate_model_card`` with
:func:`build_model_card`: the method, the paper and its BibTeX, the training dataset, the world
and the commands that work (``lerobot-eval --env.type=plato_<world>``, loading in Python). The
text is ``model_card_template.md`` (Jinja, like LeRobot's); the paper's link and BibTeX are the
dataset cards' (``plato_lerobot.datasets.cards``).
"""

from __future__ import annotations

from pathlib import Path

from huggingface_hub import ModelCard, ModelCardData

from plato_lerobot.datasets.cards import CITATION, HOMEPAGE, PAPER
from plato_lerobot.worlds.registry import WORLDS

TEMPLATE = Path(__file__).with_name("model_card_template.md")
ARXIV_ID = PAPER.rsplit("/", 1)[-1]
METHOD_TITLES = {
    "plato": "PLATO",
    "plato_pre": "PLATO-PRE",
    "plato_r": "PLATO-R",
    "play_lmp": "Play-LMP",
    "play_gcbc": "Play-GCBC",
}
ENV_PREFIX = "plato_"
SETTINGS = (  # (config field, what the card calls it); fields a method lacks are skipped
    ("horizon", "window length H (steps at 10 Hz)"),
    ("replan_horizon", "replan every (steps)"),
    ("gru_reset_every", "policy GRU reset every (steps)"),
    ("latent_dim", "latent plan size (entries of z)"),
    ("beta", "KL weight beta"),
    ("soft_boundary", "interaction soft boundary S"),
    ("goal_mode", "goal sampling"),
    ("window_sampling", "window sampling"),
    ("changepoint_weight", "changepoint loss weight"),
    ("action_head", "action head (l1: one waypoint; mixture: candidate waypoints)"),
    ("windows_per_frame", "windows per loaded frame"),
    ("optimizer_lr", "learning rate (Adam)"),
)


def world_of(config, cfg=None, dataset_meta=None) -> str | None:
    """The play world the checkpoint belongs to, e.g. ``block2d``; None when nothing says.

    In order: the env lerobot-train evaluated in (``--env.type=plato_<world>``), the training
    dataset's ``robot_type`` (``plato-record`` writes the world there, ``plato-segment`` keeps it),
    and the world whose play has the feature names training copied into the config.
    """
    env_type = getattr(getattr(cfg, "env", None), "type", None) or ""
    if env_type.startswith(ENV_PREFIX) and env_type[len(ENV_PREFIX) :] in WORLDS:
        return env_type[len(ENV_PREFIX) :]
    robot_type = getattr(dataset_meta, "robot_type", None)
    if robot_type in WORLDS:
        return robot_type
    if config.robot_names and config.object_names:
        from plato_lerobot.policies.common.world_layout import trained_layout

        layout = trained_layout(config)
        return layout.world if layout is not None else None
    return None


def import_line(policy_class: type) -> str:
    """How the card's Python example imports the policy class: from the plugin when it exports it."""
    import lerobot_policy_plato

    if getattr(lerobot_policy_plato, policy_class.__name__, None) is policy_class:
        return f"from lerobot_policy_plato import {policy_class.__name__}"
    return f"from {policy_class.__module__} import {policy_class.__name__}"


def card_data(
    model_type: str, world: str | None, dataset_repo_id: str | None, license: str | None, tags: list[str] | None
) -> ModelCardData:
    """The YAML metadata: LeRobot's fields, the dataset, and tags that link the paper on the Hub."""
    extra = {"robotics", "lerobot", "plato", model_type, f"arxiv:{ARXIV_ID}"} | ({world} if world else set())
    return ModelCardData(
        license=license or "apache-2.0",
        library_name="lerobot",
        pipeline_tag="robotics",
        tags=sorted(set(tags or []) | extra),
        model_name=model_type,
        datasets=[dataset_repo_id] if dataset_repo_id else None,
    )


def build_model_card(
    policy,
    dataset_repo_id: str | None,
    model_type: str,
    license: str | None,
    tags: list[str] | None,
    cfg=None,
    dataset_meta=None,
) -> ModelCard:
    """The card of ``policy`` (arguments as LeRobot's ``generate_model_card``); no network."""
    config = policy.config
    world = world_of(config, cfg, dataset_meta)
    dataset = None
    if dataset_meta is not None:
        dataset = {
            "episodes": dataset_meta.total_episodes,
            "frames": dataset_meta.total_frames,
            "fps": dataset_meta.fps,
        }
    training = []
    if cfg is not None:
        training = [("training steps", cfg.steps), ("batch size (frames)", cfg.batch_size), ("seed", cfg.seed)]
    settings = training + [(label, getattr(config, field)) for field, label in SETTINGS if hasattr(config, field)]
    features = list(config.input_features.items()) + list(config.output_features.items())
    repo_id = getattr(config, "repo_id", None) or "<hf_user>/<policy_repo_id>"
    return ModelCard.from_template(
        card_data(model_type, world, dataset_repo_id, license, tags),
        template_str=TEMPLATE.read_text(encoding="utf-8"),
        method_title=METHOD_TITLES.get(model_type, model_type),
        world=world,
        world_title=WORLDS[world].title if world in WORLDS else world,
        gym_id=WORLDS[world].gym_id if world in WORLDS else None,
        env_type=f"{ENV_PREFIX}{world}" if world else f"{ENV_PREFIX}<world>",
        dataset_repo_id=dataset_repo_id,
        dataset_on_hub=bool(dataset_repo_id) and not dataset_repo_id.startswith("local/"),
        dataset=dataset,
        features=features,
        settings=settings,
        policy_repo_id=repo_id,
        policy_class=type(policy).__name__,
        import_line=import_line(type(policy)),
        paper_url=PAPER,
        homepage=HOMEPAGE,
        citation=CITATION,
    )

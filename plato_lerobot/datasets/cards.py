"""Dataset cards: a per-world template (the registry entry's ``dataset_card`` in ``dataset_cards/``) inside LeRobot's own card.

The recorder and the segmentation transform describe what they wrote (world, source, hours,
primitive counts, segmentation parameters, how to train); LeRobot's ``create_lerobot_dataset_card``
wraps it with the Hub metadata. The Features table is built from the dataset's own
``meta/info.json`` features, so a raw and a segmented card each list exactly their columns.
The local README.md may name local folders; the card pushed to the Hub names repo ids only
(``hub=True`` in the callers' ``card_body``).
"""

from __future__ import annotations

from pathlib import Path

from plato_lerobot import features as F
from plato_lerobot.worlds.registry import WORLDS

PAPER = "https://arxiv.org/abs/2203.05630"  # also used by the policies' model card
HOMEPAGE = "https://sites.google.com/view/plato-corl22/home"  # the paper's project website
CITATION = """@inproceedings{belkhale2022plato,
  title={PLATO: Predicting Latent Affordances Through Object-Centric Play},
  author={Belkhale, Suneel and Sadigh, Dorsa},
  booktitle={Conference on Robot Learning (CoRL)},
  year={2022},
  eprint={2203.05630},
  archivePrefix={arXiv}
}"""

_PHASES = (
    f"{F.PHASE_PRE_INTERACTION} pre-interaction, {F.PHASE_INTERACTION} interaction, "
    f"{F.PHASE_POST_INTERACTION} after the episode's last interaction, {F.PHASE_UNASSIGNED} around a dropped over-long run"
)
# One line per key we know (the contract is plato_lerobot/features.py); other keys get "-".
MEANINGS = {
    F.OBS_STATE: "robot proprioception (the world's `agent_pos`)",
    F.OBS_ENV_STATE: "object state (the world's `environment_state`)",
    F.OBS_GOAL: "goal object state: a post-interaction object state, laid out as `observation.environment_state`",
    F.ACTION: "waypoint target tracked by the world's P-law controller",
    F.CONTACT: "raw interaction bit: the robot touches or tethers the object",
    F.CONTACT_SMOOTHED: "contact dilated over the window given above",
    F.INTERACTION_INDEX: "id of the interaction a phase 0/1 frame leads to or is in, -1 otherwise (unique with `episode_index`)",
    F.PHASE: _PHASES,
    F.INTERACTION_START: "episode-relative start of the frame's interaction (-1 if none)",
    F.INTERACTION_END: "episode-relative end (exclusive) of the frame's interaction (-1 if none)",
    F.PRE_START: "episode-relative start of the pre-interaction region (the previous run's end, or 0)",
    F.GOAL_END: "episode-relative end (exclusive) of the post-interaction region (the next run's start, or the episode's length)",
    "observation.image": "rendered RGB frames (`plato-record --video`)",
    "timestamp": "seconds since the episode's start",
    "frame_index": "frame number within the episode",
    "episode_index": "episode number",
    "index": "frame number within the dataset",
    "task_index": "row of `meta/tasks`: the scripted primitive being played (LeRobot's `task`, analysis only)",
}


def _names(names) -> str:
    """A feature's ``names`` on one line: a list, a dict of lists (LeRobot's motors style) or None."""
    if names is None:
        return "-"
    if isinstance(names, dict):
        names = [name for group in names.values() for name in (group if isinstance(group, list) else [group])]
    return ", ".join(str(name) for name in names)


def features_table(features: dict[str, dict]) -> str:
    """The Markdown table of ``features`` (``meta/info.json``'s), in the dataset's column order."""
    rows = ["| key | dtype | shape | names | meaning |", "|---|---|---|---|---|"]
    for key, feature in features.items():
        shape = tuple(feature.get("shape") or ())
        rows.append(
            f"| `{key}` | {feature.get('dtype', '-')} | {shape} | {_names(feature.get('names'))} | {MEANINGS.get(key, '-')} |"
        )
    return "\n".join(rows)


def card_description(world: str, body: str, features: dict[str, dict]) -> str:
    """The world's template with ``body`` (what this dataset holds) and its Features table filled in."""
    table = features_table(features)
    if world not in WORLDS or not WORLDS[world].dataset_card.is_file():
        return f"{body}\n\n## Features\n{table}"
    template = WORLDS[world].dataset_card
    return template.read_text().format(body=body, features=table)


def card_kwargs(world: str, body: str, features: dict[str, dict]) -> dict:
    """Arguments for LeRobot's card factory, also accepted by ``LeRobotDataset.push_to_hub``."""
    return {
        "tags": ["plato", "play", world],
        "license": "apache-2.0",
        "dataset_description": card_description(world, body, features),
        "url": HOMEPAGE,
        "paper": PAPER,
        "citation_bibtex": CITATION,
    }


def write_card(dataset, world: str, body: str) -> Path:
    """Write README.md into the dataset root (the card LeRobot's ``push_to_hub`` makes from the same kwargs)."""
    from lerobot.datasets.utils import create_lerobot_dataset_card

    kwargs = card_kwargs(world, body, dataset.meta.features)
    card = create_lerobot_dataset_card(dataset_info=dataset.meta.info, repo_id=dataset.repo_id, **kwargs)
    path = Path(dataset.root) / "README.md"
    card.save(path)
    return path

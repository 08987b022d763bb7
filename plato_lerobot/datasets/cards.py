"""Dataset cards: a per-world template (``dataset_cards/<world>.md``) inside LeRobot's own card.

The recorder and the segmentation transform describe what they wrote (world, source, hours,
primitive counts, segmentation parameters, how to train); LeRobot's ``create_lerobot_dataset_card``
wraps it with the Hub metadata, so the local README.md and the pushed card are the same.
"""

from __future__ import annotations

from pathlib import Path

from lerobot.datasets.utils import create_lerobot_dataset_card

CARD_TEMPLATES = Path(__file__).resolve().parents[1] / "dataset_cards"  # shipped inside the package
PAPER = "https://arxiv.org/abs/2203.00119"
CITATION = """@inproceedings{belkhale2022plato,
  title={PLATO: Predicting Latent Affordances Through Object-Centric Play},
  author={Belkhale, Suneel and Sadigh, Dorsa},
  booktitle={Conference on Robot Learning (CoRL)},
  year={2022}
}"""


def card_description(world: str, body: str) -> str:
    """The world's template with ``body`` (what this dataset holds) filled in."""
    template = CARD_TEMPLATES / f"{world}.md"
    if not template.exists():
        return body
    return template.read_text().format(body=body)


def card_kwargs(world: str, body: str) -> dict:
    """Arguments for LeRobot's card factory, also accepted by ``LeRobotDataset.push_to_hub``."""
    return {
        "tags": ["plato", "play", world],
        "license": "apache-2.0",
        "dataset_description": card_description(world, body),
        "paper": PAPER,
        "citation_bibtex": CITATION,
    }


def write_card(dataset, world: str, body: str) -> Path:
    """Write README.md into the dataset root (what ``push_to_hub`` would upload as the card)."""
    card = create_lerobot_dataset_card(dataset_info=dataset.meta.info, repo_id=dataset.repo_id, **card_kwargs(world, body))
    path = Path(dataset.root) / "README.md"
    card.save(path)
    return path

"""Dataset cards: the Features table comes from meta/info.json; Hub cards name repo ids only."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.datasets.utils import create_lerobot_dataset_card
from test_segment import run_cli, write_raw_dataset

from plato_lerobot import features as F
from plato_lerobot.datasets import cards
from plato_lerobot.scripts import plato_record
from plato_lerobot.worlds.registry import WORLDS

PLACEHOLDERS = ("[More Information Needed]", "https://github.com/)")


def table_keys(card: str) -> list[str]:
    """The keys of the card's Features table, in order."""
    features = card.split("## Features", 1)[1]
    return re.findall(r"^\| `([^`]+)` \|", features, flags=re.MULTILINE)


def info_keys(root: Path) -> list[str]:
    return list(json.loads((root / "meta" / "info.json").read_text())["features"])


@pytest.fixture(scope="module")
def raw_and_segmented(tmp_path_factory) -> tuple[Path, Path]:
    tmp = tmp_path_factory.mktemp("cards")
    write_raw_dataset(tmp / "raw", "local/raw")
    run_cli("--input", tmp / "raw", "--input-repo-id", "local/raw", "--output", tmp / "segmented")
    return tmp / "raw", tmp / "segmented"


def test_raw_and_segmented_cards_list_exactly_their_columns(raw_and_segmented):
    raw, segmented = raw_and_segmented
    cards.write_card(LeRobotDataset("local/raw", root=raw), "block2d", "## This dataset\nraw")
    raw_card, segmented_card = (raw / "README.md").read_text(), (segmented / "README.md").read_text()
    assert table_keys(raw_card) == info_keys(raw)
    assert table_keys(segmented_card) == info_keys(segmented)
    added = {*F.SEGMENTATION_COLUMNS, F.OBS_GOAL}
    assert added <= set(table_keys(segmented_card)) and not added & set(table_keys(raw_card))
    assert "| `observation.state` | float32 | (5,) | x, y, vx, vy, grab |" in raw_card, "dtype, shape and names"
    assert f"| `{F.PHASE}` | int64 | (1,) | - | 0 pre-interaction" in segmented_card, "meanings from features.py"
    for card in (raw_card, segmented_card):
        assert cards.HOMEPAGE in card and not any(p in card for p in PLACEHOLDERS)


@pytest.mark.parametrize("world", sorted(WORLDS))
def test_every_world_template_takes_the_table(world):
    assert WORLDS[world].dataset_card.is_file(), f"dataset_cards/{world}.md"
    features = {F.OBS_STATE: {"dtype": "float32", "shape": [2], "names": {"motors": ["x", "y"]}}}
    text = cards.card_description(world, "BODY", features)
    assert "BODY" in text and "| `observation.state` | float32 | (2,) | x, y |" in text
    assert not any(p in text for p in PLACEHOLDERS) and "{" not in text


@pytest.fixture
def captured_push(monkeypatch):
    """LeRobot's push_to_hub replaced at the network edge: what README.md and the card would be."""
    pushed = {}

    def push_to_hub(self, private=None, **card_kwargs):
        pushed["uploaded_readme"] = (Path(self.root) / "README.md").read_text()  # upload_folder sends it
        pushed["card"] = str(
            create_lerobot_dataset_card(dataset_info=self.meta.info, repo_id=self.repo_id, **card_kwargs)
        )

    monkeypatch.setattr(LeRobotDataset, "push_to_hub", push_to_hub)
    monkeypatch.setenv("HF_HUB_OFFLINE", "0")
    monkeypatch.setenv("HF_TOKEN", "hf_test_token")
    return pushed


def assert_repo_ids_only(pushed: dict, root: Path, train: str) -> None:
    for text in (pushed["uploaded_readme"], pushed["card"]):
        assert str(root) not in text and "--root" not in text and "--dataset.root" not in text, text
        assert train in text
    assert str(root) in (root / "README.md").read_text(), "the local card keeps the local folder"


def test_pushed_segmented_card_names_repo_ids_only(raw_and_segmented, captured_push, tmp_path):
    raw, _ = raw_and_segmented
    out = tmp_path / "pushed"
    run_cli(
        "--input", raw, "--input-repo-id", "local/raw", "--output", out, "--output-repo-id", "me/seg", "--push-to-hub"
    )
    assert_repo_ids_only(captured_push, out, "lerobot-train --policy.type=plato --dataset.repo_id=me/seg ")


def test_pushed_play_card_names_repo_ids_only(captured_push, tmp_path):
    root = tmp_path / "play"
    plato_record.main(
        [
            "--world",
            "block2d",
            "--episodes",
            "1",
            "--max-episode-steps",
            "20",
            "--root",
            str(root),
            "--repo-id",
            "me/play",
            "--push-to-hub",
        ]
    )
    assert_repo_ids_only(
        captured_push, root, "plato-segment --input-repo-id me/play --output-repo-id me/play_segmented"
    )
    assert "lerobot-train --policy.type=plato --dataset.repo_id=me/play_segmented\n" in captured_push["card"]

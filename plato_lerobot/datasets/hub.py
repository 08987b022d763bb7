"""Pushing datasets to the Hugging Face Hub with LeRobot's own ``push_to_hub``."""

from __future__ import annotations

import os

from huggingface_hub import get_token

from plato_lerobot.datasets.cards import card_kwargs


def require_hub_token() -> None:
    """Fail before any work is done if a push could not authenticate or reach the Hub."""
    if os.environ.get("HF_HUB_OFFLINE", "0").lower() in ("1", "true", "yes"):
        raise RuntimeError("--push-to-hub needs the Hub, but HF_HUB_OFFLINE is set. Unset it (export HF_HUB_OFFLINE=0).")
    if get_token() is None:
        raise RuntimeError(
            "--push-to-hub needs a Hugging Face token with write access: run `hf auth login` "
            "(or set HF_TOKEN), then rerun. Nothing was pushed."
        )


def push_dataset(dataset, world: str, card_body: str, private: bool = False) -> None:
    """Upload ``dataset`` (repo id given at creation) with the same card as its local README.md."""
    require_hub_token()
    dataset.push_to_hub(private=private, **card_kwargs(world, card_body))
    print(f"Pushed to https://huggingface.co/datasets/{dataset.repo_id}")

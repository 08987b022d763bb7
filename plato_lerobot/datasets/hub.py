"""Pushing datasets to the Hugging Face Hub with LeRobot's own ``push_to_hub``, and repo ids by the Hub's rules."""

from __future__ import annotations

import os

from huggingface_hub import get_token
from huggingface_hub.utils import HFValidationError, validate_repo_id

from plato_lerobot.datasets.cards import card_kwargs, write_card


class HubUnreachableError(RuntimeError):
    """``--push-to-hub`` was asked for, but the push could not authenticate or reach the Hub."""


def require_hub_token() -> None:
    """Fail before any work is done if a push could not authenticate or reach the Hub."""
    if os.environ.get("HF_HUB_OFFLINE", "0").lower() in ("1", "true", "yes"):
        raise HubUnreachableError(
            "--push-to-hub needs the Hub, but HF_HUB_OFFLINE is set. Unset it (export HF_HUB_OFFLINE=0)."
        )
    if get_token() is None:
        raise HubUnreachableError(
            "--push-to-hub needs a Hugging Face token with write access: run `hf auth login` "
            "(or set HF_TOKEN), then rerun. Nothing was pushed."
        )


def repo_id(text: str) -> str:
    """``text`` if it is a repo id by the Hub's rules (``namespace/name``, letters, digits, ``-_.``); a ValueError naming them otherwise.

    LeRobot keeps a dataset without ``--root`` at ``HF_LEROBOT_HOME/<repo id>``, so an id such as
    ``../../x`` would write outside it, and one with spaces could never be pushed.
    """
    try:
        validate_repo_id(text)
    except HFValidationError:
        raise ValueError(
            f"{text!r} is not a Hub repo id: use namespace/name of letters, digits, "
            "'-', '_' and '.', e.g. local/block2d_play or user/block2d_play"
        ) from None
    return text


def push_dataset(dataset, world: str, hub_body: str, local_body: str, private: bool = False) -> None:
    """Upload ``dataset`` (repo id given at creation) with the Hub card, made from ``hub_body``.

    LeRobot's ``push_to_hub`` uploads the whole root, README.md included, before it pushes the card
    it makes: the README.md is the Hub card during the upload (so no local path reaches the repo's
    history) and the local card (``local_body``, which may name local folders) again afterwards.
    """
    require_hub_token()
    write_card(dataset, world, hub_body)
    try:
        dataset.push_to_hub(private=private, **card_kwargs(world, hub_body, dataset.meta.features))
    finally:
        write_card(dataset, world, local_body)
    print(f"Pushed to https://huggingface.co/datasets/{dataset.repo_id}")

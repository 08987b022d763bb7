"""Argument types the commands share: each turns a library check's ValueError into argparse's own error line."""

from __future__ import annotations

import argparse

from plato_lerobot.datasets.hub import repo_id


def hub_repo_id(text: str) -> str:
    """``--repo-id`` and friends: a Hub repo id (``datasets/hub.py``'s rules), or the usage error naming them."""
    try:
        return repo_id(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def kind_weight(text: str) -> tuple[str, float]:
    """``--kind-weights tip=8``: one primitive kind and its relative weight."""
    kind, equals, weight = text.partition("=")
    try:
        value = float(weight)
    except ValueError:
        value = None
    if not (equals and kind and value is not None):
        raise argparse.ArgumentTypeError(f"expected KIND=WEIGHT (e.g. tip=8), got {text!r}")
    return kind, value


def positive(kind: type):
    """An argparse type: a finite number above 0 (``--steps 0`` trained the config's 100,000 steps)."""

    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not 0 < value < float("inf"):
            raise argparse.ArgumentTypeError(f"must be above 0 (and finite), got {text}")
        return value

    parse.__name__ = kind.__name__
    return parse

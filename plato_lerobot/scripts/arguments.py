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
    return _finite_number(kind, zero_allowed=False)


def non_negative(kind: type):
    """An argparse type: a finite number of 0 or more (a count where 0 means "none")."""
    return _finite_number(kind, zero_allowed=True)


def _finite_number(kind: type, zero_allowed: bool):
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        above_the_floor = value >= 0 if zero_allowed else value > 0  # False for NaN
        if not (above_the_floor and value < float("inf")):
            floor = "0 or more" if zero_allowed else "above 0"
            raise argparse.ArgumentTypeError(f"must be {floor} (and finite), got {text}")
        return value

    parse.__name__ = kind.__name__
    return parse

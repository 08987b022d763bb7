"""The scripted play demonstrator: chains randomised primitives without resets (docs/reference.md, 'Play episodes').

An episode is one env reset. The demonstrator draws how many primitives to chain (3-5, or the
library's ``CHAIN_LENGTH``), and before each one looks at the current scene, lists the feasible
primitives, draws one kind (push, pull, tip, ...) uniformly, or in proportion to ``kind_weights``
(the released ``--oversample_tip`` is ``{"tip": 8}``), then one of its feasible sides (or, where the
library has ``draw_choice``, one feasible primitive by its released weights: Mug3D's kinds,
Playroom3D's sequential meta-policy, which looks at the previous choice), and its random
parameters, and runs it (reach, act, wait, retreat) until it finishes or times out. The episode ends when the chain is done
or nothing is feasible. Keyboard play exposes the same ``reset`` / ``act`` / ``task`` interface,
so the recorder writes both the same way.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

# Each world's primitive library (its folder's primitives.py: Scene, feasible_choices, make_primitive)
# is imported on first use: the 3D libraries import pybullet, which Block2D play must not pay for
# (nor print its build banner).
from plato_lerobot.worlds.registry import WORLDS, primitive_library

CHAIN_LENGTH = (3, 6)  # randint range: 3-5 primitives per episode


class ScriptedPlay:
    """Scripted play for one world; ``act`` returns None when the episode is over."""

    def __init__(
        self,
        world: str,
        rng: np.random.Generator,
        chain_length: tuple[int, int] | None = None,
        action_labels: str | None = None,
        kind_weights: Mapping[str, float] | None = None,
    ):
        """``action_labels``: Block2D only, ``phase`` (default) or ``carrot`` (see worlds/block2d/primitives.py).

        ``kind_weights``: kind -> relative weight of drawing it when feasible (unnamed kinds weigh 1);
        None draws the kinds uniformly, with the random stream of recordings made before the option.
        """
        if world not in WORLDS:
            raise ValueError(f"No scripted primitives for world {world!r}; known: {sorted(WORLDS)}.")
        if action_labels is not None and world != "block2d":
            raise ValueError(f"action_labels is a Block2D option; {world!r} always records phase targets.")
        self.library = primitive_library(world)
        self.kind_weights = check_kind_weights(world, self.library, kind_weights)
        self.primitive_options = {"labels": action_labels} if action_labels else {}
        self.rng = rng
        self.chain_length = chain_length or getattr(self.library, "CHAIN_LENGTH", CHAIN_LENGTH)
        self.primitive = None
        self.previous = None  # the last primitive's choice (weighted libraries look at it)
        self.remaining = 0

    @property
    def task(self) -> str:
        """Name of the primitive being executed: the LeRobot ``task`` string of the frame."""
        return self.primitive.name if self.primitive is not None else "idle"

    def reset(self, obs: dict) -> None:
        self.remaining = int(self.rng.integers(*self.chain_length))
        self.primitive = self.previous = None

    def act(self, obs: dict) -> np.ndarray | None:
        scene = self.library.Scene.from_obs(obs)
        while True:
            if self.primitive is not None:
                action = self.primitive.act(scene)
                if action is not None:
                    return action
                self.primitive = None
            if self.remaining == 0 or not self._start_next(scene):
                return None

    def _start_next(self, scene) -> bool:
        choices = self.library.feasible_choices(scene)
        if not choices:
            return False
        draw = getattr(
            self.library, "draw_choice", None
        )  # a library with its own weights (Mug3D's, Playroom3D's released ones)
        if draw is not None:
            choice = draw(scene, choices, self.rng, self.previous)
        else:
            kind = self._draw_kind(sorted({c.kind for c in choices}))
            sides = [c for c in choices if c.kind == kind]
            choice = sides[self.rng.integers(len(sides))]
        self.previous = choice
        self.primitive = self.library.make_primitive(scene, choice, self.rng, **self.primitive_options)
        self.remaining -= 1
        return True

    def _draw_kind(self, kinds: list[str]) -> str:
        if not self.kind_weights:
            return kinds[self.rng.integers(len(kinds))]
        weights = np.array([self.kind_weights.get(kind, 1.0) for kind in kinds])
        return kinds[self.rng.choice(len(kinds), p=weights / weights.sum())]


def check_kind_weights(world: str, library, kind_weights: Mapping[str, float] | None) -> dict[str, float]:
    """The weights as a plain dict, refused when the world draws by its own weights, or a kind or weight is wrong."""
    if not kind_weights:
        return {}
    if hasattr(library, "draw_choice"):
        raise ValueError(
            f"{world!r} draws its primitives by the released weights of its own library; kind weights are for "
            f"the worlds that draw kinds uniformly."
        )
    if unknown := sorted(set(kind_weights) - set(library.KINDS)):
        raise ValueError(f"Unknown primitive kind(s) {unknown} for {world!r}; its kinds are {list(library.KINDS)}.")
    if bad := {kind: w for kind, w in kind_weights.items() if not (np.isfinite(w) and w > 0)}:
        raise ValueError(f"Kind weights must be positive finite numbers, got {bad}.")
    return {kind: float(w) for kind, w in sorted(kind_weights.items())}

"""What every world's scripted primitives share: a generator of waypoints, stepped with scenes.

Also the two interfaces play is written against: a world's primitive library (its
``worlds/<world>/primitives.py`` module) and a player (scripted, keyboard, goal-demo replay), which
the recorder steps the same way.
"""

from __future__ import annotations

from collections.abc import Generator, Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np

# A primitive's stages as one generator: it yields a waypoint and receives the next scene.
Waypoints = Generator[np.ndarray, Any, None]


class Primitive:
    """A scripted primitive: step it with the current scene until it returns None.

    ``choice`` is the world's description of what the primitive does; its ``name`` is the task
    label written to datasets.
    """

    def __init__(self, choice, waypoints: Waypoints, timeout: int):
        self.choice = choice
        self.name = choice.name
        self._waypoints = waypoints
        self._started = False
        self.steps = 0
        self.timeout = timeout

    def act(self, scene) -> np.ndarray | None:
        """The next waypoint action, or None once the primitive is finished (or timed out)."""
        if self.steps >= self.timeout:
            return None
        try:
            action = self._waypoints.send(scene) if self._started else next(self._waypoints)
        except StopIteration:
            return None
        self._started = True
        self.steps += 1
        return action


@runtime_checkable
class PrimitiveLibrary(Protocol):
    """A world's ``primitives.py`` module, as the demonstrator uses it.

    ``Scene.from_obs(obs)`` reads what the primitives look at; ``feasible_choices(scene)`` lists the
    primitives the scene allows (each a choice with ``kind`` and ``name``); ``make_primitive(scene,
    choice, rng, single=False)`` draws its random parameters and returns the running
    :class:`Primitive` (``single``: the goal generator's mode, no retreat); ``KINDS`` are its kinds.
    A library may also define ``draw_choice(scene, choices, rng, previous)`` (its own weights; the
    default is uniform over kinds, then sides) and ``CHAIN_LENGTH`` (a randint range of primitives
    per episode).
    """

    Scene: type
    KINDS: Sequence[str]

    def feasible_choices(self, scene) -> list: ...

    def make_primitive(self, scene, choice, rng: np.random.Generator, single: bool = False) -> Primitive: ...


class Player(Protocol):
    """Anything that plays an episode: ``reset`` at its start, then ``act`` until it returns None.

    ``task`` names what it is playing (the primitive in progress, ``keyboard_play``, a goal demo's
    task): the recorder writes it as each frame's LeRobot task.
    """

    @property
    def task(self) -> str: ...

    def reset(self, obs: dict) -> None: ...

    def act(self, obs: dict) -> np.ndarray | None: ...

"""What every world's scripted primitives share: a generator of waypoints, stepped with scenes."""

from __future__ import annotations

from collections.abc import Generator
from typing import Any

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

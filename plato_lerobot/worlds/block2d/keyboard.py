"""Keyboard play in Block2D: arrow keys move the ego at 120 px/s, ``g`` holds the tether (as in the paper)."""

from __future__ import annotations

import numpy as np

from plato_lerobot.play.keyboard_player import KeyboardPlayer
from plato_lerobot.worlds.block2d import constants as world

TELEOP_SPEED = 120.0  # px/s


class KeyboardPlay(KeyboardPlayer):
    """Block2D: arrows move the ego at 120 px/s, ``g`` holds the tether."""

    caption = "PLATO play: arrows move, g tethers, r new episode, Esc quits"

    def key_names(self) -> dict[int, str]:
        pg = self.pygame
        return {pg.K_LEFT: "left", pg.K_RIGHT: "right", pg.K_UP: "up", pg.K_DOWN: "down", pg.K_g: "grab"}

    def command(self, obs: dict) -> np.ndarray:
        k = self.keys
        velocity = self.smoothed(TELEOP_SPEED * np.array([k["right"] - k["left"], k["up"] - k["down"]], float))
        target = obs["agent_pos"][0:2] + velocity / world.KP
        return np.array([target[0], target[1], float(k["grab"])], np.float32)

"""Keyboard play in the 3D worlds: arrows move the gripper in x/y, ``w``/``s`` up/down, ``q``/``e`` yaw, ``g`` closes.

The held keys give an end-effector velocity (0.15 m/s, 0.8 rad/s yaw, low-pass filtered as in
Block2D), emitted as the waypoint whose P-law step is that velocity. The gripper
waypoint is 255 while ``g`` is held, else 0. Run it with ``plato-teleop --world block3d_flat``
(``--gui`` also opens pybullet's GUI); the window, keys and episode handling are the shared
:class:`~plato_lerobot.play.keyboard_player.KeyboardPlayer`.
"""

from __future__ import annotations

import numpy as np

from plato_lerobot.play.keyboard_player import KeyboardPlayer
from plato_lerobot.worlds.panda import robot as world

TELEOP_SPEED = 0.15  # m/s
TELEOP_YAW_SPEED = 0.8  # rad/s


class KeyboardPlay3D(KeyboardPlayer):
    """Panda tabletop worlds: translate and yaw the gripper, ``g`` closes it."""

    caption = "PLATO 3D play: arrows x/y, w/s up/down, q/e yaw, g grip, r new episode, Esc quits"

    def key_names(self) -> dict[int, str]:
        pg = self.pygame
        return {pg.K_LEFT: "left", pg.K_RIGHT: "right", pg.K_UP: "forward", pg.K_DOWN: "backward", pg.K_w: "up",
                pg.K_s: "down", pg.K_q: "yaw_pos", pg.K_e: "yaw_neg", pg.K_g: "grip"}  # fmt: skip

    def command(self, obs: dict) -> np.ndarray:
        k = self.keys
        velocity = self.smoothed(np.array([
            (k["right"] - k["left"]) * TELEOP_SPEED, (k["forward"] - k["backward"]) * TELEOP_SPEED,
            (k["up"] - k["down"]) * TELEOP_SPEED, (k["yaw_pos"] - k["yaw_neg"]) * TELEOP_YAW_SPEED,
        ]))  # fmt: skip
        agent = obs["agent_pos"]
        position = agent[0:3] + velocity[0:3] / world.KP  # the P-law maps this back to the velocity
        yaw = agent[5] + velocity[3] / world.KO
        gripper = world.GRIPPER_CLOSED if k["grip"] else 0.0
        return np.array([*position, np.pi, 0.0, yaw, gripper], np.float32)

"""Keyboard play for people (the paper's human play), in every world.

Block2D: arrow keys move, ``g`` holds the tether (as in the paper). The 3D worlds
(:mod:`plato_lerobot.worlds.panda.keyboard`): arrows move the gripper in x/y, ``w``/``s`` up/down,
``q``/``e`` yaw, ``g`` closes. Everywhere ``r`` ends the episode and ``Esc`` (or closing the
window) ends the session.

A player has the same ``reset`` / ``act`` / ``task`` interface as the scripted demonstrator, so
the recorder writes human play exactly like scripted play. Held keys give a velocity, low-pass
filtered 50/50 with the previous command as in the released teleop, and it is emitted as the
waypoint whose P-law velocity is that command, so datasets always hold waypoint actions.

The players live in ``worlds/block2d/keyboard.py`` and ``worlds/panda/keyboard.py`` on the shared base of
``keyboard_player.py``; each world's registry entry names its player."""

from __future__ import annotations

from plato_lerobot.play.keyboard_player import KeyboardPlayer
from plato_lerobot.worlds.registry import load, world


def make_keyboard_player(world_name: str, env) -> KeyboardPlayer:
    """The keyboard player of a world (its registry entry's ``keyboard_player``)."""
    return load(world(world_name).keyboard_player)(env)

"""Registers every policy type of the package with LeRobot (configuration modules only: light)."""

from plato_lerobot.policies.gc_act import configuration_gc_act  # noqa: F401  (gc_act: LeRobot's ACT + a goal)
from plato_lerobot.policies.gc_diffusion import configuration_gc_diffusion  # noqa: F401  (gc_diffusion)
from plato_lerobot.policies.plato import configuration_plato  # noqa: F401  (plato, plato_pre, plato_r)
from plato_lerobot.policies.play_gcbc import configuration_play_gcbc  # noqa: F401  (play_gcbc)
from plato_lerobot.policies.play_lmp import configuration_play_lmp  # noqa: F401  (play_lmp)

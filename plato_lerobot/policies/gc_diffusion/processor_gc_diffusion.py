"""Processors of ``gc_diffusion``: LeRobot's default pair with the goal appended after normalisation."""

from plato_lerobot.policies.common.goal_conditioning import make_gc_pre_post_processors

make_gc_diffusion_pre_post_processors = make_gc_pre_post_processors

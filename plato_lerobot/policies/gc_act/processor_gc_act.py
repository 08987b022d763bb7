"""Processors of ``gc_act``: LeRobot's default pair with the goal appended after normalisation."""

from plato_lerobot.policies.common.goal_conditioning import make_gc_pre_post_processors

make_gc_act_pre_post_processors = make_gc_pre_post_processors

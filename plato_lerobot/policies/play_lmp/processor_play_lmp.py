"""Processors of ``play_lmp`` (LeRobot finds them by type name)."""

from plato_lerobot.policies.common.processing import make_play_pre_post_processors

make_play_lmp_pre_post_processors = make_play_pre_post_processors

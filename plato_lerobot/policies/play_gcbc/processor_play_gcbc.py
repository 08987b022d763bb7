"""Processors of ``play_gcbc`` (LeRobot finds them by type name)."""

from plato_lerobot.policies.common.processing import make_play_pre_post_processors

make_play_gcbc_pre_post_processors = make_play_pre_post_processors

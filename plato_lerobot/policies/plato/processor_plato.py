"""Processors of ``plato``, ``plato_pre`` and ``plato_r`` (LeRobot finds them by type name)."""

from plato_lerobot.policies.common.processing import make_play_pre_post_processors

make_plato_pre_post_processors = make_play_pre_post_processors
make_plato_pre_pre_post_processors = make_play_pre_post_processors
make_plato_r_pre_post_processors = make_play_pre_post_processors

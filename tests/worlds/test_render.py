"""``render()`` in every world before ``reset()``, after it and after ``close()``.

``plato-record --video`` sizes its video feature from ``render()`` before the first episode, so a
frame must come back without a reset; and asking for it must not change what reset then draws.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from plato_lerobot.worlds import WORLDS

SIZE = 48


def make(world: str, **kwargs) -> gym.Env:
    return gym.make(WORLDS[world].gym_id, disable_env_checker=True, render_size=SIZE, **kwargs).unwrapped


@pytest.mark.parametrize("world", sorted(WORLDS))
def test_render_before_reset_gives_a_frame_of_the_right_shape_and_changes_nothing(world):
    env, fresh = make(world, render_mode="rgb_array"), make(world, render_mode="rgb_array")
    try:
        before = env.render()
        assert before.shape == (SIZE, SIZE, 3) and before.dtype == np.uint8
        obs, _ = env.reset(seed=3)
        expected, _ = fresh.reset(seed=3)  # never rendered before its reset
        for key in expected:
            np.testing.assert_array_equal(obs[key], expected[key], err_msg=key)
        after = env.render()
        assert after.shape == before.shape and after.dtype == np.uint8
        assert not np.array_equal(after, before), "after reset the frame shows the robot and the block"
        env.close()
        assert env.render().shape == (SIZE, SIZE, 3)  # closed: the empty world again, no error
    finally:
        env.close()
        fresh.close()


@pytest.mark.parametrize("world", sorted(WORLDS))
def test_gym_make_keeps_gymnasiums_reset_first_rule(world):
    env = gym.make(WORLDS[world].gym_id, render_size=SIZE)
    try:
        with pytest.raises(gym.error.ResetNeeded):
            env.render()
    finally:
        env.close()

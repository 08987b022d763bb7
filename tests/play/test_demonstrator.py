"""The scripted demonstrator's draw of a primitive kind: uniform, or by --kind-weights."""

from __future__ import annotations

import numpy as np
import pytest

from plato_lerobot.play.demonstrator import ScriptedPlay


def kind_shares(kind_weights: dict | None, kinds: list[str], draws: int = 4000) -> dict[str, float]:
    play = ScriptedPlay("block2d", np.random.default_rng(0), kind_weights=kind_weights)
    drawn = [play._draw_kind(kinds) for _ in range(draws)]
    return {kind: drawn.count(kind) / draws for kind in kinds}


def test_kinds_are_drawn_uniformly_without_weights():
    shares = kind_shares(None, ["pull", "push", "side_rotate", "tip"])
    assert all(abs(share - 0.25) < 0.03 for share in shares.values()), shares


def test_a_weighted_kind_is_drawn_in_proportion_to_its_weight():
    shares = kind_shares({"tip": 8}, ["pull", "push", "tip"])
    assert shares["tip"] == pytest.approx(0.8, abs=0.03), shares  # 8 / (1 + 1 + 8)
    assert shares["push"] == pytest.approx(0.1, abs=0.03), shares


def test_weighted_play_plays_the_weighted_kind_more_often():
    """Whole episodes of Block2D play: tip is feasible only for tall blocks on the ground, so its share grows (about 2.3x over 80 episodes), not to 8/11."""

    def tips(kind_weights):
        import gymnasium as gym

        env = gym.make("plato/Block2D-v0", disable_env_checker=True).unwrapped
        played = []
        for episode in range(40):
            play = ScriptedPlay("block2d", np.random.default_rng([0, episode]), kind_weights=kind_weights)
            obs, _ = env.reset(seed=episode)
            play.reset(obs)
            while (action := play.act(obs)) is not None:
                if not played or played[-1] is not play.primitive:
                    played.append(play.primitive)
                obs, *_ = env.step(action)
        env.close()
        return sum(p.name == "tip" for p in played), len(played)

    (uniform, n_uniform), (weighted, n_weighted) = tips(None), tips({"tip": 8})
    assert weighted / n_weighted > 1.5 * uniform / n_uniform, (uniform, n_uniform, weighted, n_weighted)

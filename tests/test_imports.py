"""Block2D code paths never import pybullet (the 3D worlds' engine): no cost, no build banner.

Checked in a fresh interpreter, since this test process may already hold pybullet.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

BLOCK2D_ONLY = textwrap.dedent(
    """
    import sys

    import gymnasium as gym
    import numpy as np

    import plato_lerobot
    import plato_lerobot.worlds.block2d.env
    from plato_lerobot.datasets import record, segment
    from plato_lerobot.scripts import plato_record
    from plato_lerobot.worlds import lerobot_envs
    from plato_lerobot.scripts import plato_record
    from plato_lerobot.play import demonstrator, keyboard
    from plato_lerobot.scripts import plato_record
    from plato_lerobot.worlds.block2d import primitives as block2d_primitives
    from plato_lerobot.scripts import plato_record

    env = gym.make("plato/Block2D-v0", task="lift")
    obs, _ = env.reset(seed=0)
    env.step(env.unwrapped.goal_demo[0])
    env.render()
    play = demonstrator.ScriptedPlay("block2d", np.random.default_rng(0))
    play.reset(obs)
    assert play.act(obs) is not None
    plato_record.main(["--world", "block2d", "--episodes", "1", "--max-episode-steps", "5",
                 "--root", sys.argv[1], "--repo-id", "local/play"])
    assert "pybullet" not in sys.modules, "a Block2D code path imported pybullet"

    import plato_lerobot.worlds.block3d_flat.env  # the probe itself works: the 3D worlds do import it
    assert "pybullet" in sys.modules
    print("OK")
    """
)


def test_block2d_paths_never_import_pybullet(tmp_path):
    result = subprocess.run([sys.executable, "-c", BLOCK2D_ONLY, str(tmp_path / "play")],
                            capture_output=True, text=True, timeout=300)  # fmt: skip
    assert result.returncode == 0 and "OK" in result.stdout, result.stdout[-2000:] + result.stderr[-3000:]

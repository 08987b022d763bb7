"""``plato-teleop``: play in a world by hand at 10 Hz, without recording (recording is ``plato-record --source keyboard``)."""

from __future__ import annotations

import argparse

from plato_lerobot.play.keyboard import make_keyboard_player
from plato_lerobot.play.keyboard_player import (  # noqa: F401  (importable from here)
    COMMAND_SMOOTHING,
    NO_DISPLAY_FIX,
    WINDOWLESS_DRIVERS,
    KeyboardPlayer,
    NoDisplayError,
    require_display,
    require_window_driver,
)
from plato_lerobot.worlds.block2d.keyboard import TELEOP_SPEED, KeyboardPlay  # noqa: F401  (importable from here)
from plato_lerobot.worlds.registry import WORLDS


def main(argv: list[str] | None = None) -> None:
    """``plato-teleop``: play in a world by hand at 10 Hz (recording is ``plato-record --source keyboard``)."""
    import time

    import gymnasium as gym

    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument("--world", default="block2d", choices=sorted(WORLDS))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--gui", action="store_true", help="3D worlds: also open pybullet's own GUI window")
    parser.add_argument("--max-steps", type=int, default=None, help="stop after this many steps (headless runs)")
    args = parser.parse_args(argv)
    require_display()  # before building the world (seconds for the 3D ones)

    kwargs = {"gui": True} if args.gui and args.world != "block2d" else {}
    env = gym.make(WORLDS[args.world].gym_id, render_mode="rgb_array", render_size=400, **kwargs).unwrapped
    player = make_keyboard_player(args.world, env)
    obs, _ = env.reset(seed=args.seed)
    player.reset(obs)
    steps = episodes = 0
    while not player.quit and (args.max_steps is None or steps < args.max_steps):
        start = time.perf_counter()
        action = player.act(obs)
        if action is None:
            if player.quit:
                break
            obs, _ = env.reset()
            player.reset(obs)
            episodes += 1
            continue
        obs, _, _, truncated, _ = env.step(action)
        steps += 1
        if truncated:
            obs, _ = env.reset()
            player.reset(obs)
            episodes += 1
        time.sleep(max(0.0, 1.0 / env.metadata["render_fps"] - (time.perf_counter() - start)))  # real time
    player.close()
    env.close()
    print(f"Played {steps} steps in {episodes + 1} episode(s).")

"""Keyboard play for people (the paper's human play): arrow keys move, ``g`` holds the tether.

:class:`KeyboardPlay` has the same ``reset`` / ``act`` / ``task`` interface as the scripted
demonstrator, so the recorder writes human play exactly like scripted play. Keys move the ego
at 120 px/s (low-pass filtered 50/50 with the previous command, as the released teleop); the
command is emitted as the waypoint whose P-law velocity is that command, so datasets always
hold waypoint actions. ``Esc`` or closing the window ends the session, ``r`` ends the episode.

Key state comes from pygame *events* rather than ``pygame.key.get_pressed`` so that the same
code runs headless under SDL's dummy video driver, where tests post the key events.
"""

from __future__ import annotations

import argparse

import numpy as np

from plato_lerobot.envs import block2d as world

TELEOP_SPEED = 120.0  # px/s
COMMAND_SMOOTHING = 0.5


class KeyboardPlay:
    """Human play through a pygame window showing the world's ``render()`` image."""

    task = "keyboard_play"

    def __init__(self, env):
        import pygame

        self.pygame = pygame
        pygame.display.init()  # key events need the video system, even under SDL's dummy driver
        self.env = env
        self.keys = {"left": False, "right": False, "up": False, "down": False, "grab": False}
        self.velocity = np.zeros(2)
        self.quit = False
        self.end_episode = False
        self.window = None

    def reset(self, obs: dict) -> None:
        self.velocity = np.zeros(2)
        self.end_episode = False

    def act(self, obs: dict) -> np.ndarray | None:
        """Read the keyboard, show the world, and return the waypoint action (None: episode over)."""
        self._handle_events()
        self._show(self.env.render())
        if self.quit or self.end_episode:
            return None
        direction = np.array([self.keys["right"] - self.keys["left"], self.keys["up"] - self.keys["down"]], float)
        self.velocity = COMMAND_SMOOTHING * self.velocity + (1 - COMMAND_SMOOTHING) * TELEOP_SPEED * direction
        target = obs["agent_pos"][0:2] + self.velocity / world.KP
        return np.array([target[0], target[1], float(self.keys["grab"])], np.float32)

    def _handle_events(self) -> None:
        pg = self.pygame
        names = {pg.K_LEFT: "left", pg.K_RIGHT: "right", pg.K_UP: "up", pg.K_DOWN: "down", pg.K_g: "grab"}
        for event in pg.event.get():
            if event.type == pg.QUIT or (event.type == pg.KEYDOWN and event.key == pg.K_ESCAPE):
                self.quit = True
            elif event.type == pg.KEYDOWN and event.key == pg.K_r:
                self.end_episode = True
            elif event.type in (pg.KEYDOWN, pg.KEYUP) and event.key in names:
                self.keys[names[event.key]] = event.type == pg.KEYDOWN

    def _show(self, image: np.ndarray) -> None:
        pg = self.pygame
        if self.window is None:
            self.window = pg.display.set_mode(image.shape[1::-1])
            pg.display.set_caption("PLATO play: arrows move, g tethers, r new episode, Esc quits")
        self.window.blit(pg.surfarray.make_surface(image.swapaxes(0, 1)), (0, 0))
        pg.display.flip()

    def close(self) -> None:
        if self.window is not None:
            self.pygame.display.quit()
            self.window = None


def main(argv: list[str] | None = None) -> None:
    """``plato-teleop``: play in a world by hand (recording is ``plato-record --source keyboard``)."""
    import time

    import gymnasium as gym

    from plato_lerobot.envs import WORLDS

    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument("--world", default="block2d", choices=sorted(WORLDS))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--max-steps", type=int, default=None, help="stop after this many steps (headless runs)")
    args = parser.parse_args(argv)

    env = gym.make(WORLDS[args.world], render_mode="rgb_array", render_size=400).unwrapped
    player = KeyboardPlay(env)
    obs, _ = env.reset(seed=args.seed)
    player.reset(obs)
    steps = episodes = 0
    while not player.quit and (args.max_steps is None or steps < args.max_steps):
        start = time.perf_counter()
        action = player.act(obs)
        if action is None:
            obs, _ = env.reset()
            player.reset(obs)
            episodes += 1
            continue
        obs, _, _, truncated, _ = env.step(action)
        steps += 1
        if truncated:
            obs, _ = env.reset()
            player.reset(obs)
        time.sleep(max(0.0, world.DT - (time.perf_counter() - start)))  # real time, 10 Hz
    player.close()
    print(f"Played {steps} steps in {episodes + 1} episode(s).")

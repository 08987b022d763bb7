"""What every world's keyboard player shares: the pygame window, the held keys, the display checks.

A world's player (``worlds/block2d/keyboard.py``, ``worlds/panda/keyboard.py``) names its keys and turns them into a
waypoint action; ``keyboard.py`` (``plato-teleop``) picks the world's player from the registry.
Key state comes from pygame *events* rather than ``pygame.key.get_pressed`` so that the same
code runs headless under SDL's dummy video driver, where tests post the key events.
"""

from __future__ import annotations

import os
import sys

import numpy as np

COMMAND_SMOOTHING = 0.5
WINDOWLESS_DRIVERS = ("offscreen", "dummy")  # SDL video drivers that show nothing and get no keys
NO_DISPLAY_FIX = (
    "run it in a desktop session or over `ssh -X`, or set SDL_VIDEODRIVER=dummy for a headless run "
    "(it gets no key presses: every frame is idle)."
)


class NoDisplayError(RuntimeError):
    """Keyboard play cannot open a window: it would record idle frames until --max-episode-steps."""


def require_display(environ=os.environ, platform: str = sys.platform) -> None:
    """Fail before any recording if keyboard play would get no window, hence no key presses.

    Without a display SDL falls back to its offscreen driver without an error, and the recorder then
    writes 2,000 idle frames per episode. On Linux and the BSDs SDL opens a window through X11
    (``DISPLAY``) or Wayland (``WAYLAND_DISPLAY``); an explicit ``SDL_VIDEODRIVER`` is the user's
    (or a test's) choice and is respected, ``dummy`` included. macOS and Windows always have one.
    """
    if environ.get("SDL_VIDEODRIVER") or not platform.startswith(("linux", "freebsd", "openbsd", "netbsd")):
        return
    if not (environ.get("DISPLAY") or environ.get("WAYLAND_DISPLAY")):
        raise NoDisplayError(
            f"Keyboard play found no display (DISPLAY and WAYLAND_DISPLAY are unset): {NO_DISPLAY_FIX}"
        )


def require_window_driver(pygame, environ=os.environ) -> None:
    """After ``pygame.display.init()``: refuse a windowless driver that SDL fell back to unasked."""
    driver = pygame.display.get_driver()
    if driver in WINDOWLESS_DRIVERS and not environ.get("SDL_VIDEODRIVER"):
        raise NoDisplayError(
            f"Keyboard play found no display (SDL fell back to its {driver!r} driver): {NO_DISPLAY_FIX}"
        )


class KeyboardPlayer:
    """A pygame window showing the world's ``render()`` image, and the keys held in it.

    Subclasses name their keys (``key_names``: pygame key -> name) and turn the held keys
    into a waypoint action (``command``).
    """

    task = "keyboard_play"
    caption = "PLATO play"

    def __init__(self, env):
        require_display()
        import pygame

        self.pygame = pygame
        try:
            pygame.display.init()  # key events need the video system, even under SDL's dummy driver
        except pygame.error as error:
            raise NoDisplayError(f"Keyboard play could not open a display ({error}): {NO_DISPLAY_FIX}") from error
        require_window_driver(pygame)
        self.env = env
        self.keys = dict.fromkeys(self.key_names().values(), False)
        self.quit = False
        self.end_episode = False
        self.window = None

    def key_names(self) -> dict[int, str]:
        raise NotImplementedError

    def command(self, obs: dict) -> np.ndarray:
        raise NotImplementedError

    def reset(self, obs: dict) -> None:
        self.velocity = None
        self.end_episode = False

    def act(self, obs: dict) -> np.ndarray | None:
        """Read the keyboard, show the world, and return the waypoint action (None: episode over)."""
        self._handle_events()
        self._show(self.env.render())
        if self.quit or self.end_episode:
            return None
        return self.command(obs)

    def smoothed(self, target_velocity: np.ndarray) -> np.ndarray:
        """The released teleop's 50/50 low-pass filter on the commanded velocity."""
        previous = np.zeros_like(target_velocity) if self.velocity is None else self.velocity
        self.velocity = COMMAND_SMOOTHING * previous + (1 - COMMAND_SMOOTHING) * target_velocity
        return self.velocity

    def _handle_events(self) -> None:
        pg, names = self.pygame, self.key_names()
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
            pg.display.set_caption(self.caption)
        self.window.blit(pg.surfarray.make_surface(image.swapaxes(0, 1)), (0, 0))
        pg.display.flip()

    def close(self) -> None:
        if self.window is not None:
            self.pygame.display.quit()
            self.window = None

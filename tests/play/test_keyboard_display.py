"""Keyboard play without a display fails at once instead of recording idle frames.

Without a display SDL silently falls back to its offscreen driver: no window, no key events, and
``plato-record --source keyboard`` wrote ``--max-episode-steps`` idle frames per episode. The
commands run in subprocesses whose environment has no display (conftest sets
``SDL_VIDEODRIVER=dummy`` for every test, which stays the way to run keyboard play headless).
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from plato_lerobot.play.keyboard_player import NoDisplayError, require_display

DISPLAY_VARIABLES = ("DISPLAY", "WAYLAND_DISPLAY", "SDL_VIDEODRIVER")


def without_display(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in DISPLAY_VARIABLES}
    return {**env, "OMP_NUM_THREADS": "1", **extra}


def run_python(code: str, env: dict[str, str]) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)


@pytest.mark.parametrize(
    "environ, platform",
    [
        ({"SDL_VIDEODRIVER": "dummy"}, "linux"),  # asked for: the headless tests
        ({"DISPLAY": ":0"}, "linux"),
        ({"WAYLAND_DISPLAY": "wayland-0"}, "linux"),
        ({}, "darwin"),  # Cocoa needs no variable
        ({}, "win32"),
    ],
)
def test_a_display_or_an_explicit_driver_is_accepted(environ, platform):
    require_display(environ, platform)


def test_no_display_is_named_with_the_fix():
    with pytest.raises(NoDisplayError, match="no display.*SDL_VIDEODRIVER=dummy"):
        require_display({}, "linux")


def test_plato_record_keyboard_without_display_fails_before_creating_the_dataset(tmp_path):
    root = tmp_path / "human"
    args = [
        "--world",
        "block2d",
        "--source",
        "keyboard",
        "--episodes",
        "1",
        "--root",
        str(root),
        "--repo-id",
        "local/h",
    ]
    done = run_python(f"from plato_lerobot.scripts.plato_record import main; main({args!r})", without_display())
    assert done.returncode != 0 and "no display" in done.stderr, done.stderr[-3000:]
    assert not root.exists()


def test_a_stale_display_that_sdl_cannot_open_is_refused():
    """DISPLAY set (ssh without X forwarding) but no X server: SDL falls back to 'offscreen'."""
    done = run_python(
        "from plato_lerobot.scripts.plato_teleop import main; main(['--world', 'block2d', '--max-steps', '3'])",
        without_display(DISPLAY=":99"),
    )
    assert done.returncode != 0 and "no display" in done.stderr, done.stderr[-3000:]
    assert "Played" not in done.stdout

"""Without system FFmpeg, our commands print at most one line about it, never torchcodec tracebacks."""

from __future__ import annotations

import logging
import subprocess
import sys
from pathlib import Path

import pytest
from test_segment import write_raw_dataset

from plato_lerobot.datasets import ffmpeg

BIN = Path(sys.executable).parent


@pytest.mark.slow  # default suite under 15 minutes on 2 cores; `make test-all` runs it
@pytest.mark.parametrize("video", [False, True], ids=["state-only", "video"])
def test_plato_segment_prints_no_torchcodec_traceback(tmp_path, video):
    """A fresh process, as a user runs it: LeRobot opens two datasets, each used to log ~100 lines."""
    write_raw_dataset(tmp_path / "raw", "local/raw", video=video)
    done = subprocess.run(
        [BIN / "plato-segment", "--input", tmp_path / "raw", "--output", tmp_path / "out"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    printed = done.stdout + done.stderr
    assert done.returncode == 0, printed[-3000:]
    assert "Traceback" not in printed and "libtorchcodec" not in printed, printed[-3000:]
    about_it = [line for line in printed.splitlines() if "torchcodec" in line.lower() or "ffmpeg" in line.lower()]
    assert len(about_it) <= (1 if video else 0), about_it
    if about_it:
        assert "apt-get install ffmpeg" in about_it[0], "the one line names the fix"


def test_the_filter_drops_only_the_torchcodec_warning():
    """Other LeRobot warnings on the same logger, and errors, still get through."""
    keep = ffmpeg.TorchcodecLoadWarning().filter
    record = lambda message, level=logging.WARNING: logging.LogRecord("x", level, "", 0, message, None, None)  # noqa: E731
    assert not keep(
        record("Could not load libtorchcodec...\n'torchcodec' is installed but cannot be loaded (see the error above).")
    )
    assert not keep(
        record("'torchcodec' is not available in your platform, falling back to 'pyav' as a default decoder")
    )
    assert keep(record("'pyav' failed to decode a frame"))
    assert keep(record("Could not import third-party plugin: lerobot_policy_x", logging.ERROR))


def test_in_lerobots_commands_the_warning_becomes_one_line_once():
    """What the plugin installs for lerobot-train / lerobot-eval: the first warning shortened, repeats dropped."""
    keep = ffmpeg.TorchcodecLoadWarningInOneLine().filter
    traceback_warning = (
        "Could not load libtorchcodec...\n'torchcodec' is installed but cannot be loaded (see the error above)."
    )
    first = logging.LogRecord("x", logging.WARNING, "", 0, traceback_warning, None, None)
    assert keep(first)
    assert "\n" not in first.getMessage() and "apt-get install ffmpeg" in first.getMessage()
    assert not keep(logging.LogRecord("x", logging.WARNING, "", 0, traceback_warning, None, None))
    assert keep(logging.LogRecord("x", logging.WARNING, "", 0, "'pyav' failed to decode a frame", None, None))


def test_our_commands_drop_it_even_with_the_plugin_loaded():
    """Both filters on LeRobot's logger (a plato command that imported the plugin): nothing gets through."""
    logger = logging.getLogger(ffmpeg.LEROBOT_BACKEND_LOGGER)
    before = list(logger.filters)
    try:
        ffmpeg.shorten_missing_ffmpeg()
        ffmpeg.quiet_missing_ffmpeg()
        ffmpeg.shorten_missing_ffmpeg()  # idempotent
        assert len(logger.filters) - len(before) <= 2
        record = logging.LogRecord(
            "x", logging.WARNING, "", 0, "'torchcodec' is installed but cannot be loaded", None, None
        )
        assert not logger.filter(record)
    finally:
        logger.filters[:] = before

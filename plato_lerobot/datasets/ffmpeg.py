"""FFmpeg missing: one line from our commands instead of LeRobot's torchcodec tracebacks.

Without the system FFmpeg libraries, ``import torchcodec`` fails with the traceback of each of its
five loaders, and LeRobot logs all of it (~100 lines) as one warning every time it picks a video
backend (each ``LeRobotDataset`` it opens), then falls back to PyAV. Image-less play datasets never
decode video, so the warning says nothing about our data. ``quiet_missing_ffmpeg`` drops exactly that
warning (a logging filter on LeRobot's ``import_utils`` logger: every other record passes, and real
errors still raise), and ``note_missing_ffmpeg`` says it once, in one line, where video is used.
LeRobot's own commands (``lerobot-train``, ``lerobot-eval``), which import our plugin module, get
``shorten_missing_ffmpeg`` instead: the first such warning is kept as one line with the fix, since
there it may concern someone else's video dataset.
"""

from __future__ import annotations

import functools
import importlib
import importlib.util
import logging
import sys

LEROBOT_BACKEND_LOGGER = "lerobot.utils.import_utils"  # where get_safe_default_video_backend logs
INSTALL_HINT = "install FFmpeg (Debian/Ubuntu: sudo apt-get install ffmpeg; see README.md, 'FFmpeg')"


class TorchcodecLoadWarning(logging.Filter):
    """Rejects LeRobot's "torchcodec cannot be loaded / is not available" warnings, nothing else."""

    def filter(self, record: logging.LogRecord) -> bool:
        if getattr(record, "torchcodec_missing", False):  # already shortened by the one-line filter
            return False
        message = record.getMessage()
        return not ("'torchcodec'" in message and ("cannot be loaded" in message or "not available" in message))


class TorchcodecLoadWarningInOneLine(TorchcodecLoadWarning):
    """Lets the first of those warnings through, rewritten as one line that names the fix; drops the rest."""

    def __init__(self) -> None:
        super().__init__()
        self.said = False

    def filter(self, record: logging.LogRecord) -> bool:
        if TorchcodecLoadWarning.filter(self, record):
            return True
        if self.said:
            return False
        self.said = True
        record.torchcodec_missing = True
        record.msg, record.args, record.exc_info = (
            f"torchcodec cannot load its FFmpeg libraries; LeRobot decodes video with PyAV instead. "
            f"To use torchcodec, {INSTALL_HINT}.",
            (),
            None,
        )
        return True


def _add_filter_once(kind: type[logging.Filter]) -> None:
    logger = logging.getLogger(LEROBOT_BACKEND_LOGGER)
    if not any(type(f) is kind for f in logger.filters):
        logger.addFilter(kind())


def quiet_missing_ffmpeg() -> None:
    """Drop the warning (idempotent: every command may call it; wins over ``shorten_missing_ffmpeg``)."""
    _add_filter_once(TorchcodecLoadWarning)


def shorten_missing_ffmpeg() -> None:
    """Keep the first warning as one line, drop its repeats (idempotent)."""
    _add_filter_once(TorchcodecLoadWarningInOneLine)


@functools.cache
def torchcodec_loads() -> bool:
    """Whether torchcodec (LeRobot's default video decoder) can load its FFmpeg libraries."""
    if importlib.util.find_spec("torchcodec") is None:
        return False
    try:
        importlib.import_module("torchcodec")
    except (ImportError, OSError, RuntimeError):  # the ones LeRobot itself falls back on
        return False
    return True


@functools.cache
def note_missing_ffmpeg(command: str) -> None:
    """Print one line (once per command) when video is involved and torchcodec cannot load."""
    if not torchcodec_loads():
        print(
            f"{command}: FFmpeg libraries not found, so torchcodec cannot load; video is decoded with PyAV "
            f"instead. To use torchcodec, {INSTALL_HINT}.",
            file=sys.stderr,
        )

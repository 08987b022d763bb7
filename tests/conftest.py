"""Test isolation: everything offline, every cache inside a temporary folder.

The variables are set in ``pytest_configure`` (before any test module imports LeRobot or
``datasets``, which read them at import time) so that subprocesses such as ``lerobot-train``
inherit them too.
"""

import os
import shutil
import subprocess
import sys
import tempfile

import pytest

_CACHE_ROOT = tempfile.mkdtemp(prefix="plato-tests-hf-")


def pytest_configure(config):
    os.environ["HF_HUB_OFFLINE"] = "1"
    os.environ["HF_LEROBOT_HOME"] = os.path.join(_CACHE_ROOT, "lerobot")
    os.environ["HF_DATASETS_CACHE"] = os.path.join(_CACHE_ROOT, "datasets")
    os.environ["SDL_VIDEODRIVER"] = "dummy"
    os.environ["SDL_AUDIODRIVER"] = "dummy"
    os.environ["WANDB_MODE"] = "disabled"
    os.environ.setdefault("MPLBACKEND", "Agg")
    # One BLAS/OpenMP thread per process: tests start several processes on 2 cores, and
    # oversubscribed torch threads were measured 10-50x slower here.
    os.environ.setdefault("OMP_NUM_THREADS", "1")


def pytest_unconfigure(config):
    shutil.rmtree(_CACHE_ROOT, ignore_errors=True)


@pytest.fixture(scope="session")
def block2d_play(tmp_path_factory) -> dict:
    """4 recorded Block2D episodes (seed 0) and their segmented copy, made once for every test module
    that only reads them (``plato-record`` and ``plato-segment`` as subprocesses, as a user runs them)."""
    root = tmp_path_factory.mktemp("block2d_play")
    raw, segmented = root / "raw", root / "segmented"
    for command in (
        [
            "plato_lerobot.scripts.plato_record",
            "--world",
            "block2d",
            "--episodes",
            "4",
            "--root",
            str(raw),
            "--repo-id",
            "local/raw",
            "--seed",
            "0",
        ],
        [
            "plato_lerobot.scripts.plato_segment",
            "--input",
            str(raw),
            "--input-repo-id",
            "local/raw",
            "--output",
            str(segmented),
            "--output-repo-id",
            "local/segmented",
        ],
    ):
        done = subprocess.run([sys.executable, "-m", *command], capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, f"{command[0]} failed:\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
    return {"raw": raw, "segmented": segmented}

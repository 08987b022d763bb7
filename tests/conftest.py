"""Test isolation: everything offline, every cache inside a temporary folder.

The variables are set in ``pytest_configure`` (before any test module imports LeRobot or
``datasets``, which read them at import time) so that subprocesses such as ``lerobot-train``
inherit them too.
"""

import os
import shutil
import tempfile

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

"""The wheel holds the whole package, its configs and its cards, and an install of it works outside the checkout."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from helpers import REPO


def source_copy(target: Path) -> Path:
    """The checkout's files (tracked, or new and not ignored) in ``target``: setuptools' build/ never sees stale files."""
    listed = subprocess.run(
        ["git", "ls-files", "--cached", "--others", "--exclude-standard"],
        cwd=REPO,
        check=True,
        capture_output=True,
        text=True,
    ).stdout.splitlines()
    for name in listed:
        if (REPO / name).is_file():
            (target / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(REPO / name, target / name)
    return target


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    source, out = source_copy(tmp_path_factory.mktemp("source")), tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(out), str(source)],
        check=True,
        capture_output=True,
    )
    (path,) = out.glob("*.whl")
    return path


@pytest.fixture(scope="module")
def installed(wheel, tmp_path_factory) -> Path:
    """The wheel installed into a folder of its own (dependencies: this environment's)."""
    site = tmp_path_factory.mktemp("site")
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(site), str(wheel)],
        check=True,
        capture_output=True,
    )
    return site


def outside_the_checkout(site: Path, tmp_path: Path, *args: str, timeout: int = 120) -> subprocess.CompletedProcess:
    """Run ``args`` from ``tmp_path`` with the installed wheel first on the path (not the checkout's package)."""
    env = {**os.environ, "PYTHONPATH": str(site)}
    return subprocess.run(args, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=timeout)


def test_the_wheel_holds_every_module_config_and_card(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    modules = {
        str(path.relative_to(REPO))
        for package in ("plato_lerobot", "lerobot_policy_plato")
        for path in (REPO / package).rglob("*.py")
    }
    assert modules - names == set(), "modules missing from the wheel: list them in pyproject's packages"
    configs = {
        f"plato_lerobot/configs/{path.relative_to(REPO / 'configs')}" for path in (REPO / "configs").rglob("*.json")
    }
    cards = {f"plato_lerobot/dataset_cards/{path.name}" for path in (REPO / "dataset_cards").glob("*.md")}
    assert len(configs) >= 35 and len(cards) == 5
    assert (configs | cards) - names == set()
    assert "plato_lerobot/policies/common/model_card_template.md" in names


def test_an_installed_wheel_finds_its_configs_and_cards_without_the_checkout(installed, tmp_path):
    probe = (
        "import plato_lerobot, json\n"
        "from plato_lerobot.worlds.registry import WORLDS\n"
        "from plato_lerobot.benchmark.runner import policy_overrides\n"
        "from plato_lerobot.datasets.cards import card_description\n"
        "print(plato_lerobot.__file__)\n"
        "print(WORLDS['block2d'].config('plato'))\n"
        "print(policy_overrides('block3d_flat', 'plato', 'cpu'))\n"
        "print('Mug3D' in card_description('mug3d_platforms', 'body', {}))\n"
    )
    result = outside_the_checkout(installed, tmp_path, sys.executable, "-c", probe)
    assert result.returncode == 0, result.stderr
    package, config, flags, card = result.stdout.splitlines()
    assert package.startswith(str(installed)) and config.startswith(str(installed))
    assert "--policy.input_clip=10.0" in flags and card == "True"


@pytest.mark.slow
def test_an_installed_wheel_runs_the_smoke_benchmark(installed, tmp_path):
    """The benchmark's whole pipeline from a wheel install, outside the checkout (about 3 minutes on 2 cores)."""
    result = outside_the_checkout(
        installed,
        tmp_path,
        str(Path(sys.executable).parent / "plato-benchmark"),
        "--world",
        "block2d",
        "--preset",
        "smoke",
        "--jobs",
        "2",
        "--output",
        "bench",
        "--no-tsne",
        timeout=900,
    )
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert (tmp_path / "bench" / "results.md").is_file()

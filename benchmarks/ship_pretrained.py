"""Put a benchmark run's checkpoint into the repository as a pretrained policy, with its model card.

    python benchmarks/ship_pretrained.py outputs/bench_cpu --method plato --seed 0 --out pretrained/block2d/plato

Copies the run's ``pretrained_model`` (config, safetensors weights, processors) without the optimiser
state and without ``train_config.json`` (it names the training machine's folders and only serves
``--resume``). ``README.md`` is the model card the policy writes for the Hub (``generate_model_card``),
its commands naming the shipped folder, followed by the run's own evaluation: success per task as
``plato-benchmark`` measured it.
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path
from types import SimpleNamespace

from huggingface_hub import constants
from lerobot.datasets import LeRobotDatasetMetadata
from lerobot.policies.factory import get_policy_class

import plato_lerobot  # noqa: F401  (registers the policies)
from plato_lerobot.benchmark.presets import METHOD_NAMES, task_title
from plato_lerobot.benchmark.runner import RunKey, load_benchmark
from plato_lerobot.policies.common.checkpoint_check import require_safe_checkpoint

SKIPPED = ("train_config.json",)


def evaluation_table(world: str, evaluated: dict, episodes: int) -> str:
    """The run's success per task as markdown."""
    tasks = evaluated["tasks"]
    lines = ["| task | success |", "|---|---|"]
    lines += [
        f"| {task_title(world, task)} | {100 * value['success']:.0f} % ({value['n_episodes']} episodes) |"
        for task, value in tasks.items()
    ]
    lines.append(f"| **all** | **{100 * evaluated['overall_success']:.1f} %** |")
    return "\n".join(lines) + f"\n\n`lerobot-eval`, {episodes} episodes per task."


def ship(folder: Path, method: str, seed: int, out: Path) -> Path:
    bench = load_benchmark(folder)
    key = RunKey(method, seed)
    source = require_safe_checkpoint(bench.checkpoint(key))
    evaluated = json.loads((bench.run_dir(key) / "eval.done.json").read_text())
    trained = json.loads((Path(source) / "train_config.json").read_text())
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    for path in sorted(Path(source).iterdir()):
        if path.is_file() and path.name not in SKIPPED:
            shutil.copy2(path, out / path.name)

    policy = get_policy_class(method).from_pretrained(str(out))
    policy.config.repo_id = str(out)  # the card's commands then load the shipped folder
    dataset = bench.data("play_segmented")
    meta = LeRobotDatasetMetadata(trained["dataset"]["repo_id"], root=dataset)
    cfg = SimpleNamespace(
        steps=trained["steps"],
        batch_size=trained["batch_size"],
        seed=trained["seed"],
        env=SimpleNamespace(type=bench.env_type),
    )
    card = policy.generate_model_card(
        trained["dataset"]["repo_id"], method, "apache-2.0", ["plato", bench.world], cfg=cfg, dataset_meta=meta
    )
    preset = bench.preset
    text = str(card) + (
        f"\n## This checkpoint\n\n{METHOD_NAMES.get(method, method)}, seed {seed} of `plato-benchmark --world "
        f"{bench.world} --preset {preset.name}` ({preset.hours_of_play:g} h of scripted play, "
        f"{preset.steps} steps x {preset.batch_size} frames x {preset.windows_per_frame} windows). "
        "Its evaluation on the benchmark's seeds:\n\n"
        f"{evaluation_table(bench.world, evaluated, preset.episodes_per_task)}\n"
    )
    (out / "README.md").write_text(text)
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("folder", type=Path, help="a finished plato-benchmark --output folder")
    parser.add_argument("--method", default="plato")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, required=True, help="e.g. pretrained/block2d/plato")
    args = parser.parse_args(argv)
    constants.HF_HUB_OFFLINE = True  # a local copy asks nothing of the Hub (a push validates the card)
    out = ship(args.folder, args.method, args.seed, args.out)
    size = sum(path.stat().st_size for path in out.iterdir())
    print(f"{out}: {len(list(out.iterdir()))} files, {size / 1e6:.1f} MB")


if __name__ == "__main__":
    main()

"""Sim-to-real noise study on a finished ``plato-benchmark`` folder: success against observation noise,
with and without training noise (the paper's Block-Real model was trained with object-state noise).

    python benchmarks/noise_study.py outputs/bench_cpu --methods plato play_gcbc --seed 0 \\
        --train-noise 0.1 --world-noise 0 5 10 [--jobs 2]

For each method the benchmark's own run (no training noise) and one more run trained, with the same
data, budget and seed, with ``--policy.state_noise_std=S`` on ``observation.environment_state``
(S is a fraction of each entry's std, after normalisation; docs/training.md, "Noise options").
Every checkpoint is scored by ``lerobot-eval`` on all tasks at each ``--env.object_noise_std``
(noise on the object's observed position, in the world's length unit: Block2D pixels). Stages
are kept like the benchmark's own (``runs/<method>+train_noise<S>/``, ``eval_world_noise<W>/``),
so a rerun resumes. Writes ``noise_study.md``, ``noise_study.json`` and ``noise_study.png`` into
the benchmark folder.
"""

from __future__ import annotations

import argparse
import concurrent.futures
from pathlib import Path

from plato_lerobot.benchmark.runner import Benchmark, RunKey, load_benchmark, write_json

LENGTH_UNIT = {"block2d": "px"}  # the 3D worlds: metres


def training_variants(method: str, seed: int, train_noise: float) -> list[tuple[RunKey, float]]:
    """The benchmark's own run and, for ``train_noise`` > 0, the same run trained with object-state noise."""
    keys = [(RunKey(method, seed), 0.0)]
    if train_noise > 0:
        keys.append(
            (
                RunKey(
                    method,
                    seed,
                    f"train_noise{train_noise:g}",
                    (
                        f"--policy.state_noise_std={train_noise:g}",
                        '--policy.state_noise_keys=["observation.environment_state"]',
                    ),
                ),
                train_noise,
            )
        )
    return keys


def evaluate_under_noise(
    bench: Benchmark, key: RunKey, train_noise: float, dataset, world_noise: list[float]
) -> list[dict]:
    bench.train(key, dataset)
    rows = []
    for noise in world_noise:
        flags, label = (
            ((), "eval") if noise == 0 else ((f"--env.object_noise_std={noise:g}",), f"eval_world_noise{noise:g}")
        )
        result = bench.evaluate(key, flags, label)
        rows.append(
            {
                "method": key.method,
                "seed": key.seed,
                "train_noise": train_noise,
                "world_noise": noise,
                "success": result["overall_success"],
                "tasks": {task: value["success"] for task, value in result["tasks"].items()},
                "n_episodes": sum(value["n_episodes"] for value in result["tasks"].values()),
            }
        )
    return rows


def write_table(rows: list[dict], world: str, world_noise: list[float], folder: Path) -> Path:
    unit = LENGTH_UNIT.get(world, "m")
    header = (
        "| method | training noise (x std) | " + " | ".join(f"world noise {w:g} {unit}" for w in world_noise) + " |"
    )
    lines = [f"# Noise study: {world}, success % over all tasks", "", header, "|---|---|" + "---|" * len(world_noise)]
    for method, train_noise in dict.fromkeys((r["method"], r["train_noise"]) for r in rows):
        cells = [
            next(r for r in rows if (r["method"], r["train_noise"], r["world_noise"]) == (method, train_noise, w))
            for w in world_noise
        ]
        lines.append(f"| {method} | {train_noise:g} | " + " | ".join(f"{100 * c['success']:.1f}" for c in cells) + " |")
    episodes = rows[0]["n_episodes"]
    lines += [
        "",
        f"{episodes} episodes per cell (all tasks), seed {rows[0]['seed']}; per-task success in noise_study.json.",
    ]
    path = folder / "noise_study.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def plot(rows: list[dict], world: str, folder: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3.5))
    for method, train_noise in dict.fromkeys((r["method"], r["train_noise"]) for r in rows):
        points = [
            (r["world_noise"], 100 * r["success"])
            for r in rows
            if (r["method"], r["train_noise"]) == (method, train_noise)
        ]
        ax.plot(
            *zip(*points, strict=True),
            marker="o",
            linestyle="-" if train_noise == 0 else "--",
            label=f"{method}, training noise {train_noise:g}",
        )
    ax.set_xlabel(f"observation noise on the object position ({LENGTH_UNIT.get(world, 'm')})")
    ax.set_ylabel("success % (all tasks)")
    ax.set_ylim(0, 100)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = folder / "noise_study.png"
    fig.savefig(path, dpi=120)
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("benchmark", type=Path, help="a plato-benchmark output folder (data and runs)")
    parser.add_argument("--methods", nargs="+", default=["plato", "play_gcbc"])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--train-noise", type=float, default=0.1, help="--policy.state_noise_std of the noisy runs")
    parser.add_argument("--world-noise", type=float, nargs="+", default=[0.0, 5.0, 10.0])
    parser.add_argument("--jobs", type=int, default=1)
    args = parser.parse_args()
    if args.train_noise < 0 or any(w < 0 for w in args.world_noise):
        raise SystemExit("--train-noise and --world-noise must be >= 0.")
    bench = load_benchmark(args.benchmark)
    unknown = [m for m in args.methods if m not in bench.preset.methods]
    if unknown:
        raise SystemExit(
            f"{unknown} not in this benchmark's methods {list(bench.preset.methods)}: its runs are the baseline."
        )
    dataset = bench.play_data("play", bench.preset.hours_of_play, seed=0)  # recorded by the benchmark: kept
    keys = [pair for method in args.methods for pair in training_variants(method, args.seed, args.train_noise)]
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        parts = pool.map(lambda pair: evaluate_under_noise(bench, *pair, dataset, args.world_noise), keys)
        rows = [row for part in parts for row in part]
    write_json(
        args.benchmark / "noise_study.json", {"world": bench.world, "world_noise": args.world_noise, "rows": rows}
    )
    table = write_table(rows, bench.world, args.world_noise, args.benchmark)
    figure = plot(rows, bench.world, args.benchmark)
    print(table.read_text() + f"\nwritten: {table}, {figure}, {args.benchmark / 'noise_study.json'}")


if __name__ == "__main__":
    main()

"""One training change against a finished ``plato-benchmark``: the same play, budget and seeds, with
extra ``--policy.*`` flags, scored by ``lerobot-eval`` like the benchmark's own runs.

    python benchmarks/ablation.py outputs/bench3d_cpu --method plato --seeds 0 1 --name input_clip10 \\
        --flags=--policy.input_clip=10 [--flags=--policy.other=v ...] [--jobs 2]

A learning change goes in only with such a table beside the runs it would replace (the project's
rule for deviations from the released code). Trains ``runs/<method>+<name>/seed<k>`` with the
flags (stages kept and resumed like the benchmark's), then writes ``ablation_<name>.md`` and
``.json`` into the benchmark folder: success per task and seed for the benchmark's run and the
variant, their final training L1 and the largest KL their training logs show (a spike: over 1e6).
"""

from __future__ import annotations

import argparse
import concurrent.futures
import re
from pathlib import Path

import numpy as np

from plato_lerobot.benchmark.cli import world_tasks
from plato_lerobot.benchmark.presets import METHOD_NAMES
from plato_lerobot.benchmark.runner import Benchmark, RunKey, load_benchmark, write_json

KL_LINE = re.compile(r"step:\S+ .*? kl:(?P<kl>[\d.e+-]+)")
SPIKE = 1e6


def largest_logged_kl(bench: Benchmark, key: RunKey) -> float | None:
    log = bench.out / "logs" / f"train_{key.folder}_seed{key.seed}.log"
    if not log.exists():
        return None
    values = [float(m["kl"]) for line in log.read_text(errors="replace").splitlines() if (m := KL_LINE.search(line))]
    return max(values) if values else None


def train_and_evaluate(bench: Benchmark, key: RunKey, dataset) -> dict:
    trained = bench.train(key, dataset)
    evaluated = bench.evaluate(key)
    return {"variant": key.variant or "benchmark", "seed": key.seed, "success": evaluated["overall_success"],
            "tasks": {task: value["success"] for task, value in evaluated["tasks"].items()},
            "n_episodes": sum(value["n_episodes"] for value in evaluated["tasks"].values()),
            "final_l1": trained.get("final_l1"), "train_s": trained["train_s"], "max_kl": largest_logged_kl(bench, key)}


def write_table(rows: list[dict], bench: Benchmark, method: str, name: str, flags: list[str]) -> Path:
    tasks = world_tasks(bench.world)
    lines = [f"# Ablation `{name}`: {METHOD_NAMES.get(method, method)} on {bench.world}, preset {bench.preset.name}",
             "", f"The benchmark's runs against the same runs trained with {' '.join(f'`{f}`' for f in flags)}: same play, "
             f"budget and seeds, {rows[0]['n_episodes']} `lerobot-eval` episodes per run. Success %.", "",
             "| run | seed | " + " | ".join(tasks) + " | avg | final L1 | largest logged KL |",
             "|---|---|" + "---|" * (len(tasks) + 3)]
    for row in rows:
        kl = "-" if row["max_kl"] is None else f"{row['max_kl']:.3g}"
        l1 = "-" if row["final_l1"] is None else f"{row['final_l1']:.3f}"
        lines.append(f"| {row['variant']} | {row['seed']} | " + " | ".join(f"{100 * row['tasks'][t]:.0f}" for t in tasks)
                     + f" | {100 * row['success']:.1f} | {l1} | {kl} |")
    lines.append("")
    for variant in dict.fromkeys(r["variant"] for r in rows):
        mine = [r for r in rows if r["variant"] == variant]
        spikes = sum(r["max_kl"] is not None and r["max_kl"] > SPIKE for r in mine)
        lines.append(f"- {variant}: {100 * np.mean([r['success'] for r in mine]):.1f} % over seeds "
                     f"{[r['seed'] for r in mine]}; KL spikes (> {SPIKE:.0e}) in {spikes} of {len(mine)} runs.")
    path = bench.out / f"ablation_{name}.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("benchmark", type=Path, help="a plato-benchmark output folder (data and runs)")
    parser.add_argument("--method", default="plato")
    parser.add_argument("--seeds", type=int, nargs="+", help="default: the benchmark's")
    parser.add_argument("--name", required=True, help="the variant's name (its runs: runs/<method>+<name>)")
    parser.add_argument("--flags", action="append", required=True,
                        help="a --policy.* flag of the variant, as --flags=--policy.x=v; repeat for more")
    parser.add_argument("--jobs", type=int, default=1)
    args = parser.parse_args()
    if not re.fullmatch(r"[A-Za-z0-9_.-]+", args.name):
        raise SystemExit(f"--name {args.name!r}: use letters, digits, '_', '.' or '-' (it names a folder).")
    if bad := [f for f in args.flags if not f.startswith("--policy.")]:
        raise SystemExit(f"--flags {bad}: only --policy.* flags change what a method learns; pass each as --flags=--policy.x=v.")
    bench = load_benchmark(args.benchmark)
    if args.method not in bench.preset.methods:
        raise SystemExit(f"{args.method!r} is not in this benchmark's methods {list(bench.preset.methods)}: "
                         "its runs are the baseline.")
    seeds = args.seeds or list(bench.preset.seeds)
    dataset = bench.play_data("play", bench.preset.hours_of_play, seed=0)  # recorded by the benchmark: kept
    keys = [key for seed in seeds for key in (RunKey(args.method, seed), RunKey(args.method, seed, args.name, tuple(args.flags)))]
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        rows = list(pool.map(lambda key: train_and_evaluate(bench, key, dataset), keys))
    write_json(args.benchmark / f"ablation_{args.name}.json",
               {"world": bench.world, "method": args.method, "name": args.name, "flags": args.flags, "rows": rows})
    table = write_table(rows, bench, args.method, args.name, args.flags)
    print(table.read_text() + f"\nwritten: {table}, {args.benchmark / f'ablation_{args.name}.json'}")


if __name__ == "__main__":
    main()

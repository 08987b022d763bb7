"""One training change against a finished ``plato-benchmark``: the same play, budget and seeds, with
extra ``--policy.*`` flags, scored by ``lerobot-eval`` like the benchmark's own runs.

    python benchmarks/ablation.py outputs/bench3d_cpu --method plato --seeds 0 1 --name input_clip10 \\
        --flags=--policy.input_clip=10 [--flags=--policy.other=v ...] [--jobs 2]
    python benchmarks/ablation.py outputs/bench3d_cpu --method play_lmp play_gcbc --name input_clip10 \\
        --flags=--policy.input_clip=10 --baseline-from docs/results/block3d_flat_cpu_without_clip.json --jobs 2

A learning change goes in only with such a table beside the runs it would replace (the project's
rule for deviations from the released code). Trains ``runs/<method>+<name>/seed<k>`` with the
flags (stages kept and resumed like the benchmark's), then writes ``ablation_<name>.md`` and
``.json`` into the benchmark folder: success per task and seed for the benchmark's run and the
variant, their final training L1 and the largest KL their training logs show (a spike: over 1e6).

Several methods share one pool of jobs, seed-major (an interrupted ablation has every method at
its first seeds). ``--baseline-from`` reads the benchmark's rows from a committed results file
(``plato-benchmark``'s ``results.json``) instead of retraining them: the pipeline is deterministic,
so a rerun reproduces them (check one seed with ``plato-benchmark --methods M --seeds 0``); the
file holds no per-seed L1 or KL, so those cells stay empty.

``--test-time`` is for flags that change only how a trained policy acts (``TEST_TIME_FIELDS``:
``--policy.flush_horizon``, ``--policy.replan_horizon``): nothing is retrained; the benchmark's own
checkpoints are evaluated again with the flags (``runs/<method>/seed<k>/eval+<name>``, same
evaluation seeds and episodes), so the two rows of a seed are one checkpoint acting two ways.

    python benchmarks/ablation.py outputs/bench3d_cpu --method plato play_lmp play_gcbc --test-time \
        --name gru_memory --flags=--policy.flush_horizon=1000 --jobs 2
"""

from __future__ import annotations

import argparse
import concurrent.futures
import json
import re
from pathlib import Path

import numpy as np

from plato_lerobot.benchmark.presets import METHOD_NAMES
from plato_lerobot.benchmark.runner import Benchmark, RunKey, load_benchmark, write_json
from plato_lerobot.policies.common.config import TEST_TIME_FIELDS
from plato_lerobot.scripts.plato_benchmark import world_tasks

KL_LINE = re.compile(r"step:\S+ .*? kl:(?P<kl>[\d.e+-]+)")
SPIKE = 1e6


def largest_logged_kl(bench: Benchmark, key: RunKey) -> float | None:
    log = bench.out / "logs" / f"train_{key.folder}_seed{key.seed}.log"
    if not log.exists():
        return None
    values = [float(m["kl"]) for line in log.read_text(errors="replace").splitlines() if (m := KL_LINE.search(line))]
    return max(values) if values else None


def table_row(bench: Benchmark, key: RunKey, variant: str, trained: dict, evaluated: dict) -> dict:
    return {
        "method": key.method,
        "variant": variant,
        "seed": key.seed,
        "success": evaluated["overall_success"],
        "tasks": {task: value["success"] for task, value in evaluated["tasks"].items()},
        "n_episodes": sum(value["n_episodes"] for value in evaluated["tasks"].values()),
        "final_l1": trained.get("final_l1"),
        "train_s": trained["train_s"],
        "max_kl": largest_logged_kl(bench, key),
    }


def train_and_evaluate(bench: Benchmark, key: RunKey, dataset) -> list[dict]:
    trained = bench.train(key, dataset)
    return [table_row(bench, key, key.variant or "benchmark", trained, bench.evaluate(key))]


def evaluate_again(bench: Benchmark, key: RunKey, name: str, flags: list[str], dataset) -> list[dict]:
    """The benchmark's run of ``key`` as evaluated by the benchmark, and its checkpoint evaluated again with
    the test-time ``flags``."""
    trained = bench.train(key, dataset)  # the benchmark's own training: kept, or trained as it would be
    again = bench.evaluate(key, tuple(flags), label=f"eval+{name}")
    return [
        table_row(bench, key, "benchmark", trained, bench.evaluate(key)),
        table_row(bench, key, name, trained, again),
    ]


def flag_field(flag: str) -> str:
    """``--policy.flush_horizon=1000`` -> ``flush_horizon``."""
    return flag.removeprefix("--policy.").split("=", 1)[0]


def check_flags(flags: list[str], test_time: bool) -> None:
    """Refuse flags the mode cannot apply: training flags at test time, and test-time fields in a retraining."""
    if bad := [f for f in flags if not f.startswith("--policy.")]:
        raise SystemExit(
            f"--flags {bad}: only --policy.* flags change what a method learns; pass each as --flags=--policy.x=v."
        )
    fields = {flag: flag_field(flag) for flag in flags}
    if test_time and (learned := [f for f, name in fields.items() if name not in TEST_TIME_FIELDS]):
        raise SystemExit(
            f"--test-time --flags {learned}: these change what a policy learns, so a trained checkpoint cannot "
            f"take them; only {list(TEST_TIME_FIELDS)} act at test time. Drop --test-time to retrain with them."
        )
    if not test_time and (acting := [f for f, name in fields.items() if name in TEST_TIME_FIELDS]):
        raise SystemExit(
            f"--flags {acting}: these change only how a trained policy acts; add --test-time to evaluate the "
            "benchmark's checkpoints with them instead of retraining."
        )


def committed_rows(path: Path, method: str, seeds: list[int]) -> list[dict]:
    """The benchmark's rows of ``method`` from a committed ``results.json`` (per-seed task success)."""
    table = json.loads(Path(path).read_text())
    found = {m["method"]: m for m in table["methods"]}
    if method not in found:
        raise SystemExit(f"--baseline-from {path} has no {method!r} row (it has {sorted(found)}).")
    row = found[method]
    if missing := [s for s in seeds if s not in row["seeds"]]:
        raise SystemExit(f"--baseline-from {path}: {method} has seeds {row['seeds']}, not {missing}.")
    rows = []
    for seed in seeds:
        at = row["seeds"].index(seed)
        tasks = {task: cell["per_seed"][at] / 100.0 for task, cell in row["tasks"].items()}
        per_task = row["tasks"][next(iter(tasks))]["n_episodes"] // len(row["seeds"])
        rows.append(
            {
                "method": method,
                "variant": "benchmark",
                "seed": seed,
                "success": float(np.mean(list(tasks.values()))),
                "tasks": tasks,
                "n_episodes": per_task * len(tasks),
                "final_l1": None,
                "train_s": None,
                "max_kl": None,
                "source": str(path),
            }
        )
    return rows


def write_table(
    rows: list[dict], bench: Benchmark, method: str, name: str, flags: list[str], test_time: bool
) -> list[str]:
    """The markdown section of one method: its benchmark rows and variant rows, per seed."""
    tasks = world_tasks(bench.world)
    source = {r["source"] for r in rows if r.get("source")}
    flagged = " ".join(f"`{f}`" for f in flags)
    lines = [
        f"## {METHOD_NAMES.get(method, method)}",
        "",
        (
            f"The benchmark's checkpoints as the benchmark evaluated them, and evaluated again with {flagged} "
            "(nothing retrained)"
            if test_time
            else f"The benchmark's runs against the same runs trained with {flagged}"
        )
        + ": "
        + ("same budget and seeds" if source else "same play, budget and seeds")
        + f", {rows[-1]['n_episodes']} `lerobot-eval` episodes per run. Success %."
        + (
            f" Benchmark rows from `{source.pop()}` (the same play only where the copy-baseline L1 agrees)."
            if source
            else ""
        ),
        "",
        "| run | seed | " + " | ".join(tasks) + " | avg | final L1 | largest logged KL |",
        "|---|---|" + "---|" * (len(tasks) + 3),
    ]
    for row in rows:
        kl = "-" if row["max_kl"] is None else f"{row['max_kl']:.3g}"
        l1 = "-" if row["final_l1"] is None else f"{row['final_l1']:.3f}"
        lines.append(
            f"| {row['variant']} | {row['seed']} | "
            + " | ".join(f"{100 * row['tasks'][t]:.0f}" for t in tasks)
            + f" | {100 * row['success']:.1f} | {l1} | {kl} |"
        )
    lines.append("")
    for variant in dict.fromkeys(r["variant"] for r in rows):
        mine = [r for r in rows if r["variant"] == variant]
        spikes = sum(r["max_kl"] is not None and r["max_kl"] > SPIKE for r in mine)
        logged = sum(r["max_kl"] is not None for r in mine)
        lines.append(
            f"- {variant}: {100 * np.mean([r['success'] for r in mine]):.1f} % over seeds "
            f"{[r['seed'] for r in mine]}; KL spikes (> {SPIKE:.0e}) in {spikes} of {logged} logged runs."
        )
    return lines + [""]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("benchmark", type=Path, help="a plato-benchmark output folder (data and runs)")
    parser.add_argument("--method", nargs="+", default=["plato"], help="one or more methods (one pool of jobs)")
    parser.add_argument("--seeds", type=int, nargs="+", help="default: the benchmark's")
    parser.add_argument("--name", required=True, help="the variant's name (its runs: runs/<method>+<name>)")
    parser.add_argument(
        "--flags",
        action="append",
        required=True,
        help="a --policy.* flag of the variant, as --flags=--policy.x=v; repeat for more",
    )
    parser.add_argument(
        "--baseline-from",
        type=Path,
        metavar="RESULTS_JSON",
        help="read the benchmark's rows from this committed results.json instead of retraining them",
    )
    parser.add_argument(
        "--test-time",
        action="store_true",
        help=f"the flags only change how a trained policy acts ({', '.join(TEST_TIME_FIELDS)}): evaluate the "
        "benchmark's checkpoints again with them, retrain nothing",
    )
    parser.add_argument("--jobs", type=int, default=1)
    args = parser.parse_args()
    if not re.fullmatch(r"[A-Za-z0-9_.-]+", args.name):
        raise SystemExit(f"--name {args.name!r}: use letters, digits, '_', '.' or '-' (it names a folder).")
    check_flags(args.flags, args.test_time)
    if args.test_time and args.baseline_from:
        raise SystemExit(
            "--test-time with --baseline-from: a test-time ablation evaluates the benchmark's own checkpoints, "
            "so their own evaluations are the baseline; drop --baseline-from."
        )
    bench = load_benchmark(args.benchmark)
    if args.baseline_from is None and (absent := [m for m in args.method if m not in bench.preset.methods]):
        raise SystemExit(
            f"{absent} not in this benchmark's methods {list(bench.preset.methods)}: its runs are the "
            "baseline (or give --baseline-from a results.json that has them)."
        )
    seeds = args.seeds or list(bench.preset.seeds)
    committed = {m: committed_rows(args.baseline_from, m, seeds) for m in args.method} if args.baseline_from else {}
    dataset = bench.play_data("play", bench.preset.hours_of_play, seed=0)  # recorded by the benchmark: kept
    runs = [(method, seed) for seed in seeds for method in args.method]  # seed-major
    if args.test_time:  # one job per checkpoint: the benchmark's evaluation and the evaluation with the flags
        keys = [RunKey(method, seed) for method, seed in runs]
    else:  # each benchmark run (unless committed) before its variant
        keys = [
            key
            for method, seed in runs
            for key in ([] if committed else [RunKey(method, seed)])
            + [RunKey(method, seed, args.name, tuple(args.flags))]
        ]

    def measure(key: RunKey) -> list[dict]:
        if args.test_time:
            return evaluate_again(bench, key, args.name, args.flags, dataset)
        return train_and_evaluate(bench, key, dataset)

    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        measured = [row for rows_of_key in pool.map(measure, keys) for row in rows_of_key]
    rows = [*(row for method_rows in committed.values() for row in method_rows), *measured]
    by_method = {
        m: sorted((r for r in rows if r["method"] == m), key=lambda r: (r["seed"], r["variant"] != "benchmark"))
        for m in args.method
    }
    write_json(
        args.benchmark / f"ablation_{args.name}.json",
        {
            "world": bench.world,
            "methods": args.method,
            "name": args.name,
            "flags": args.flags,
            "test_time": args.test_time,
            "baseline_from": str(args.baseline_from) if args.baseline_from else None,
            "rows": rows,
        },
    )
    lines = [f"# Ablation `{args.name}` on {bench.world}, preset {bench.preset.name}", ""]
    for method, method_rows in by_method.items():
        lines += write_table(method_rows, bench, method, args.name, args.flags, args.test_time)
    table = args.benchmark / f"ablation_{args.name}.md"
    table.write_text("\n".join(lines))
    print(table.read_text() + f"\nwritten: {table}, {args.benchmark / f'ablation_{args.name}.json'}")


if __name__ == "__main__":
    main()

"""One success table at chosen training budgets: ``learning_curve.py`` runs over several seeds, beside a benchmark's rows.

A learning curve scores every checkpoint of one training; run it once per training seed (``--seed k``,
evaluated on the benchmark's seeds 100000 + k onwards) and this makes the table the runs give at one
checkpoint each, e.g. LeRobot's policies at PLATO's number of samples and at their plateau:

    python benchmarks/curve_table.py --world block2d \\
        --row "GC-ACT=outputs/curves/act_seed*@6000" --row "GC-ACT=outputs/curves/act_seed*@18000" \\
        --benchmark docs/results/block2d_cpu.json --out docs/results/block2d_cpu_lerobot_plateau.json

``--row LABEL=GLOB[@STEP]``: GLOB matches ``learning_curve.py --out`` folders (one method each, one per
seed); STEP is the checkpoint (default: each run's last). ``--benchmark`` adds the rows of a
``plato-benchmark`` results.json. Every row states steps, batch size, windows per frame and so the
samples seen (steps x batch x windows), with success per task as mean (std-err) over seeds. Prints
the markdown table and writes ``--out`` (JSON: every row with its per-seed numbers and settings, and
``--description``: the machine and commands).
"""

from __future__ import annotations

import argparse
import glob
import json
from pathlib import Path

from lerobot.configs.policies import PreTrainedConfig

from plato_lerobot.benchmark.presets import task_title
from plato_lerobot.benchmark.results import fmt, mean_se
from plato_lerobot.scripts.plato_benchmark import world_tasks
from plato_lerobot.worlds.registry import WORLDS


def parse_row(text: str) -> tuple[str, str, int | None]:
    """``LABEL=GLOB[@STEP]`` -> (label, glob, step or None)."""
    label, sep, pattern = text.partition("=")
    if not sep or not label or not pattern:
        raise argparse.ArgumentTypeError(f"--row {text!r}: write LABEL=GLOB[@STEP]")
    pattern, at, step = pattern.partition("@")
    if at and not step.isdigit():
        raise argparse.ArgumentTypeError(f"--row {text!r}: STEP must be a positive integer")
    return label, pattern, int(step) if at else None


def curve_point(folder: Path, step: int | None) -> tuple[dict, dict]:
    """(the run's settings, its checkpoint at ``step``) from one learning_curve.json."""
    path = folder / "learning_curve.json"
    if not path.is_file():
        raise SystemExit(f"{folder} holds no learning_curve.json: is the learning_curve.py run finished?")
    run = json.loads(path.read_text())
    if len(run["curves"]) != 1:
        raise SystemExit(f"{path} holds {len(run['curves'])} methods; pass one run per method and seed")
    ((method, points),) = run["curves"].items()
    chosen = points[-1] if step is None else next((p for p in points if p["step"] == step), None)
    if chosen is None:
        raise SystemExit(f"{path} has no checkpoint at step {step} (it has {[p['step'] for p in points]})")
    return {"method": method, **run["args"], "policy_flags": run["policy_flags"][method]}, chosen


def effective_policy_fields(method: str, flags: list[str]) -> dict[str, str]:
    """The policy fields a run's ``--policy.*`` flags really set, as lerobot-train reads them.

    The last of repeated flags wins (argparse), and a flag that sets a field to its default sets
    nothing, so a run that names a default explicitly (a config that later changed its default,
    overridden back) is the same recipe as one that never named it.
    """
    defaults = PreTrainedConfig.get_choice_class(method)()
    fields = dict(flag.removeprefix("--policy.").partition("=")[::2] for flag in flags)
    return {key: value for key, value in fields.items() if str(getattr(defaults, key, None)).lower() != value.lower()}


def curve_row(label: str, pattern: str, step: int | None, tasks: list[str]) -> dict:
    """One row from the runs GLOB matches: one seed each, one method, one budget."""
    folders = sorted(Path(p) for p in glob.glob(pattern))
    if not folders:
        raise SystemExit(f"--row {label}: {pattern!r} matches no folder")
    runs = [curve_point(folder, step) for folder in folders]
    settings = [s for s, _ in runs]
    seeds = [int(s["seed"]) for s in settings]
    if len(set(seeds)) != len(seeds):
        raise SystemExit(f"--row {label}: the runs repeat a seed ({seeds}); one run per seed")
    for key in ("method", "world", "batch_size", "steps", "episodes"):
        if len({json.dumps(s[key]) for s in settings}) != 1:
            raise SystemExit(f"--row {label}: the runs differ in {key}; a row is one recipe over seeds")
    recipes = [effective_policy_fields(s["method"], s["policy_flags"]) for s in settings]
    if any(recipe != recipes[0] for recipe in recipes):
        raise SystemExit(f"--row {label}: the runs differ in their policy settings {recipes}; a row is one recipe")
    points = [p for _, p in runs]
    per_task = {task: mean_se([p["tasks"][task] for p in points]) for task in tasks}
    average = mean_se([sum(p["tasks"][t] for t in tasks) / len(tasks) for p in points])
    first = settings[0]
    batch = int(first["batch_size"])
    return {
        "label": label,
        "method": first["method"],
        "source": [str(f) for f in folders],
        "seeds": seeds,
        "steps": points[0]["step"],
        "batch_size": batch,
        "windows_per_frame": points[0]["samples"] // (points[0]["step"] * batch),
        "samples": points[0]["samples"],
        "trained_steps": int(first["steps"]),  # a checkpoint before the end saw a schedule still running
        "policy_flags": [f"--policy.{key}={value}" for key, value in recipes[0].items()],  # beyond the defaults
        "episodes_per_task": int(first["episodes"]),
        "tasks": {
            t: {"mean": m, "se": se, "per_seed": [p["tasks"][t] for p in points]} for t, (m, se) in per_task.items()
        },
        "average": {
            "mean": average[0],
            "se": average[1],
            "per_seed": [sum(p["tasks"][t] for t in tasks) / len(tasks) for p in points],
        },
    }


def benchmark_rows(path: Path, tasks: list[str]) -> list[dict]:
    """The method rows of a plato-benchmark results.json, in this table's layout."""
    results = json.loads(path.read_text())
    rows = []
    for row in results["methods"]:
        per_seed = [sum(row["tasks"][t]["per_seed"][i] for t in tasks) / len(tasks) for i in range(len(row["seeds"]))]
        mean, se = mean_se(per_seed)
        windows = row.get("windows_per_frame", 1)
        rows.append(
            {
                "label": row["name"],
                "method": row["method"],
                "source": [str(path)],
                "seeds": row["seeds"],
                "steps": row["steps"],
                "batch_size": row["batch_size"],
                "windows_per_frame": windows,
                "samples": row["steps"] * row["batch_size"] * windows,
                "trained_steps": row["steps"],
                "policy_flags": row["policy_flags"],
                "episodes_per_task": results["preset"]["episodes_per_task"],
                "tasks": {t: {k: row["tasks"][t][k] for k in ("mean", "se", "per_seed")} for t in tasks},
                "average": {"mean": mean, "se": se, "per_seed": per_seed},
            }
        )
    return rows


def markdown(world: str, tasks: list[str], rows: list[dict]) -> str:
    titles = [task_title(world, t) for t in tasks]
    lines = [
        "| method | seeds | steps x batch x windows | samples | " + " | ".join(titles) + " | average |",
        "|---" * (len(tasks) + 5) + "|",
    ]
    for row in rows:
        budget = f"{row['steps']} x {row['batch_size']}" + (
            f" x {row['windows_per_frame']}" if row["windows_per_frame"] > 1 else ""
        )
        cells = [fmt(row["tasks"][t]["mean"], row["tasks"][t]["se"]) for t in tasks]
        average = fmt(row["average"]["mean"], row["average"]["se"])
        lines.append(
            f"| {row['label']} | {len(row['seeds'])} | {budget} | {row['samples']:,} | "
            + " | ".join(cells)
            + f" | **{average}** |"
        )
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--world", default="block2d", choices=sorted(WORLDS))
    parser.add_argument("--row", type=parse_row, action="append", default=[], help="LABEL=GLOB[@STEP], repeatable")
    parser.add_argument("--benchmark", type=Path, action="append", default=[], help="a plato-benchmark results.json")
    parser.add_argument("--description", default="", help="what made the runs: machine, date, commands")
    parser.add_argument("--out", type=Path, required=True, help="the table as JSON")
    args = parser.parse_args()
    if not args.row and not args.benchmark:
        parser.error("give at least one --row or --benchmark")
    tasks = world_tasks(args.world)
    rows = [r for path in args.benchmark for r in benchmark_rows(path, tasks)]
    rows += [curve_row(label, pattern, step, tasks) for label, pattern, step in args.row]
    table = markdown(args.world, tasks, rows)
    print(table)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    summary = {"description": args.description, "world": args.world, "tasks": tasks, "rows": rows}
    args.out.write_text(json.dumps(summary, indent=1))
    print(f"-> {args.out}")


if __name__ == "__main__":
    main()

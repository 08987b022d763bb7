"""Tables (results.md / .csv / .json) and the paper-style grouped bar chart."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

from plato_lerobot.benchmark.presets import METHOD_NAMES, paper_value, task_title
from plato_lerobot.policies.common.config import split_test_time
from plato_lerobot.worlds.registry import WORLDS

SEGMENTATION_TEXT = {  # how the play was segmented (Preset.segmentation)
    "contact": "segmented at contact (the recorded sensor)",
    "motion": "segmented without the contact sensor (`plato-segment --from-motion`: robot state and tracked object)",
}


def mean_se(values: list[float]) -> tuple[float, float | None]:
    """Mean and standard error (std with ddof 1 / sqrt(n)); se None with one value."""
    array = np.asarray(values, dtype=float)
    if len(array) == 0:
        return float("nan"), None
    if len(array) == 1:
        return float(array[0]), None
    return float(array.mean()), float(array.std(ddof=1) / math.sqrt(len(array)))


def fmt(mean: float, se: float | None) -> str:
    if mean != mean:  # nan
        return "-"
    return f"{mean:.1f} ({se:.1f})" if se is not None else f"{mean:.1f}"


def aggregate(
    world: str,
    tasks: list[str],
    methods: list[str],
    trainings: list[dict],
    evals: list[dict],
    preset: dict,
    copy_baseline_l1: float | None = None,
    diagnoses: list[dict] | None = None,
) -> dict:
    """Everything results.* show: per method x task success % mean (se) over seeds, paper values, timing,
    and the plato-diagnose summary where there is one."""
    rows = []
    for method in methods:
        runs = sorted((e for e in evals if e["method"] == method), key=lambda e: e["seed"])  # per_seed follows seeds
        trains = [t for t in trainings if t["method"] == method]
        per_task = {}
        for task in tasks:
            values = [100.0 * r["tasks"][task]["success"] for r in runs if task in r["tasks"]]
            episodes = sum(r["tasks"][task]["n_episodes"] for r in runs if task in r["tasks"])
            mean, se = mean_se(values)
            paper = paper_value(world, method, task)
            per_task[task] = {
                "mean": mean,
                "se": se,
                "per_seed": values,
                "n_seeds": len(values),
                "n_episodes": episodes,
                "paper_mean": paper[0] if paper else None,
                "paper_se": paper[1] if paper else None,
            }
        means = [v["mean"] for v in per_task.values() if v["mean"] == v["mean"]]
        train_s = mean_se([t["train_s"] for t in trains])
        sps = mean_se([t["samples_per_s"] for t in trains])
        rows.append(
            {
                "method": method,
                "name": METHOD_NAMES.get(method, method),
                "seeds": sorted(r["seed"] for r in runs),
                "tasks": per_task,
                "average": float(np.mean(means)) if means else float("nan"),
                "train_s_mean": train_s[0],
                "train_s_se": train_s[1],
                "samples_per_s_mean": sps[0],
                "samples_per_s_se": sps[1],
                "steps": trains[0]["steps"] if trains else None,
                "batch_size": trains[0]["batch_size"] if trains else None,
                "eval_s_mean": mean_se([r["eval_s"] for r in runs])[0],
                "final_l1_mean": mean_se([t["final_l1"] for t in trains if t.get("final_l1") is not None])[0],
                "data_fraction_mean": mean_se(
                    [t["data_fraction"] for t in trains if t.get("data_fraction") is not None]
                )[0],
                "windows_per_frame": trains[0].get("windows_per_frame", 1) if trains else 1,
                "policy_flags": row_flags(trains[0] if trains else {}, runs[0] if runs else {}),
                "diagnose": summarise_diagnoses([d for d in diagnoses or [] if d["method"] == method]),
            }
        )
    return {
        "world": world,
        "tasks": tasks,
        "titles": [task_title(world, t) for t in tasks],
        "preset": preset,
        "paper_source": WORLDS[world].paper.source if WORLDS[world].paper else None,
        "methods": rows,
        "copy_baseline_l1": copy_baseline_l1,
    }


def row_flags(training: dict, evaluation: dict) -> list[str]:
    """A row's ``--policy.*`` settings: what its training learned with, then how its evaluation acted
    (the test-time periods; an evaluation from before they were kept apart acted with its training's)."""
    learned, acted = split_test_time(training.get("policy_flags", []))
    return learned + evaluation.get("test_time_flags", acted)


# What may differ between the parts of one table (the description is the preset's prose, e.g. its time estimate).
MERGEABLE_PRESET_KEYS = ("seeds", "diagnose_episodes", "description")
WEIGHTED_ROW_KEYS = ("train_s_mean", "samples_per_s_mean", "eval_s_mean", "final_l1_mean", "data_fraction_mean")
SAME_ROW_KEYS = ("steps", "batch_size", "windows_per_frame", "policy_flags")


class MergeError(ValueError):
    """Results that are not parts of one table (another world, budget or play, or a seed twice)."""


def merge(parts: list[tuple[str, dict]]) -> dict:
    """One table from ``results.json`` files of the same benchmark run on disjoint seeds.

    A long benchmark is often run a few seeds at a time (another session, another output folder):
    the parts must share the world, the tasks, the preset (all but its seeds and diagnosis episodes),
    each method's budget and flags, and the play (the same copy-baseline L1, to the last digit). The
    success cells are recomputed from the per-seed values, exactly as :func:`aggregate` would over
    all seeds at once. The timing means are averaged with the parts' seed counts as weights; their
    std-errors cannot be recovered from the parts' summaries, so they are left out (None), and
    ``merged_from`` keeps each part's file, seeds and training time.
    """
    if len(parts) < 2:
        raise MergeError("give at least two results.json files to merge")
    (first_name, first), rest = parts[0], parts[1:]
    for name, part in rest:
        check_same_table(first_name, first, name, part)
    seeds = [seed for _, part in parts for seed in part["preset"]["seeds"]]
    if len(set(seeds)) != len(seeds):
        raise MergeError(
            f"a seed appears in more than one part ({', '.join(f'{n}: {p["preset"]["seeds"]}' for n, p in parts)}): "
            "a table counts each training seed once; merge parts with disjoint --seeds"
        )
    rows = [
        merge_rows(first["tasks"], [part_row(name, part, row["method"]) for name, part in parts])
        for row in first["methods"]
    ]
    diagnosed = [
        part["preset"]["diagnose_episodes"] for _, part in parts if any(r.get("diagnose") for r in part["methods"])
    ]
    preset = {**first["preset"], "seeds": sorted(seeds)}
    if diagnosed:
        preset["diagnose_episodes"] = diagnosed[0]
    return {
        **first,
        "preset": preset,
        "methods": rows,
        "merged_from": [
            {
                "file": name,
                "seeds": part["preset"]["seeds"],
                "train_s_mean": {row["method"]: row["train_s_mean"] for row in part["methods"]},
            }
            for name, part in parts
        ],
    }


def check_same_table(first_name: str, first: dict, name: str, part: dict) -> None:
    """Refuse, naming the difference, unless ``part`` is another seed range of ``first``'s benchmark."""
    differences = [
        f"{key}: {first.get(key)!r} in {first_name}, {part.get(key)!r} in {name}"
        for key in ("world", "tasks", "copy_baseline_l1")
        if first.get(key) != part.get(key)
    ]
    keys = (set(first["preset"]) | set(part["preset"])) - set(MERGEABLE_PRESET_KEYS)
    differences += [
        f"preset {key}: {first['preset'].get(key)!r} in {first_name}, {part['preset'].get(key)!r} in {name}"
        for key in sorted(keys)
        if first["preset"].get(key) != part["preset"].get(key)
    ]
    methods = [[row["method"] for row in table["methods"]] for table in (first, part)]
    if methods[0] != methods[1]:
        differences.append(f"methods: {methods[0]} in {first_name}, {methods[1]} in {name}")
    else:
        differences += [
            f"{row['method']} {key}: {row.get(key)!r} in {first_name}, {other.get(key)!r} in {name}"
            for row, other in zip(first["methods"], part["methods"], strict=True)
            for key in SAME_ROW_KEYS
            if row.get(key) != other.get(key)
        ]
    if differences:
        raise MergeError(
            f"{name} is not another seed range of {first_name}'s benchmark (only the seeds and the diagnosis "
            "episodes may differ; copy_baseline_l1 tells the play apart):\n  " + "\n  ".join(differences)
        )


def part_row(name: str, part: dict, method: str) -> dict:
    row = next(r for r in part["methods"] if r["method"] == method)
    if short := [t for t, cell in row["tasks"].items() if len(cell["per_seed"]) != len(row["seeds"])]:
        raise MergeError(f"{name}: {method} has no success on every seed for {short}; rerun its evaluations")
    return row


def merge_rows(tasks: list[str], rows: list[dict]) -> dict:
    """One method's row over all parts: cells from the per-seed values, timings seed-weighted."""
    by_seed = {seed: row for row in rows for seed in row["seeds"]}
    seeds = sorted(by_seed)
    cells = {}
    for task in tasks:
        values = [by_seed[s]["tasks"][task]["per_seed"][by_seed[s]["seeds"].index(s)] for s in seeds]
        mean, se = mean_se(values)
        cells[task] = {
            **rows[0]["tasks"][task],
            "mean": mean,
            "se": se,
            "per_seed": values,
            "n_seeds": len(values),
            "n_episodes": sum(row["tasks"][task]["n_episodes"] for row in rows),
        }
    merged = {
        **rows[0],
        "seeds": seeds,
        "tasks": cells,
        "average": float(np.mean([cell["mean"] for cell in cells.values()])),
        "train_s_se": None,
        "samples_per_s_se": None,
        "diagnose": merge_diagnoses([row.get("diagnose") for row in rows]),
    }
    for key in WEIGHTED_ROW_KEYS:
        merged[key] = seed_weighted([(row.get(key), len(row["seeds"])) for row in rows])
    return merged


def merge_diagnoses(summaries: list[dict | None]) -> dict | None:
    """The parts' plato-diagnose summaries, averaged with their seed counts as weights."""
    summaries = [s for s in summaries if s]
    if len(summaries) <= 1:
        return summaries[0] if summaries else None
    merged = {**summaries[0], "seeds": sorted(seed for s in summaries for seed in s["seeds"])}
    for key, value in summaries[0].items():
        if isinstance(value, float):
            merged[key] = seed_weighted([(s.get(key), len(s["seeds"])) for s in summaries])
    return merged


def seed_weighted(values: list[tuple[float | None, int]]) -> float | None:
    """The mean of the parts' values (None: the part has none) weighted by their seed counts."""
    present = [(value, weight) for value, weight in values if value is not None]
    if not present:
        return None
    return float(np.average([v for v, _ in present], weights=[w for _, w in present]))


def summarise_diagnoses(reports: list[dict]) -> dict | None:
    """Mean over seeds and tasks of plato-diagnose's numbers: success with the prior's and the
    posterior's z (%, posterior None for methods without a latent) and robot speed against the goal demos'."""
    if not reports:
        return None

    def average(source: str | None, key: str) -> float | None:
        """Over seeds and tasks; a task without the value (no contact in any episode) is left out."""
        rows = [row for report in reports for row in report["tasks"].values()]
        values = [(row[source] if source else row).get(key) for row in rows if source is None or source in row]
        values = [value for value in values if value is not None]
        return float(np.mean(values)) if values else None

    prior, posterior = average("prior", "success"), average("posterior", "success")
    return {
        "seeds": sorted(r["seed"] for r in reports),
        "episodes_per_task": reports[0]["episodes_per_task"],
        "prior_success": 100.0 * prior,
        "posterior_success": None if posterior is None else 100.0 * posterior,
        "robot_speed": average("prior", "speed"),
        "unit": reports[0].get("distance_unit", "px"),
        "demo_speed": average(None, "demo_speed"),
        "robot_contact_speed": average("prior", "contact_speed"),
        "demo_contact_speed": average(None, "demo_contact_speed"),
        "robot_approach_speed": average("prior", "approach_speed"),
        "demo_approach_speed": average(None, "demo_approach_speed"),
    }


def markdown(results: dict) -> str:
    tasks, titles = results["tasks"], results["titles"]
    preset = results["preset"]
    lines = [
        f"# PLATO benchmark: {results['world']}, preset `{preset['name']}`",
        "",
        f"Success % per task, mean (std-err) over seeds {preset['seeds']}, {preset['episodes_per_task']} "
        f"episodes per task and seed (`lerobot-eval`); **paper** rows: "
        f"{results['paper_source'] or 'none for this world'}. Play: {preset['hours_of_play']} h scripted, "
        f"{SEGMENTATION_TEXT[preset.get('segmentation', 'contact')]}"
        + (
            f", {preset['false_contact']:g} % of the interactions made false contacts"
            if preset.get("false_contact")
            else ""
        )
        + "".join(f", {kind} drawn x{weight:g}" for kind, weight in preset.get("kind_weights", {}).items())
        + ".",
        "",
        "| method | " + " | ".join(titles) + " | avg |",
        "|---|" + "---|" * (len(tasks) + 1),
    ]
    for row in results["methods"]:
        cells = [fmt(row["tasks"][t]["mean"], row["tasks"][t]["se"]) for t in tasks]
        lines.append(f"| {row['name']} (ours) | " + " | ".join(cells) + f" | {fmt(row['average'], None)} |")
        if any(row["tasks"][t]["paper_mean"] is not None for t in tasks):
            paper = [
                fmt(row["tasks"][t]["paper_mean"], row["tasks"][t]["paper_se"])
                if row["tasks"][t]["paper_mean"] is not None
                else "-"
                for t in tasks
            ]
            avg = np.mean([row["tasks"][t]["paper_mean"] for t in tasks if row["tasks"][t]["paper_mean"] is not None])
            lines.append(f"| {row['name']} (paper) | " + " | ".join(paper) + f" | {avg:.1f} |")
    copy_l1 = results.get("copy_baseline_l1")
    lines += [
        "",
        "| method | steps x batch (x windows per frame) | training time (s) | samples/s | LeRobot data share "
        "of a step | eval time per seed (s) | final training L1 |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in results["methods"]:
        l1, data = row.get("final_l1_mean"), row.get("data_fraction_mean")
        k = row.get("windows_per_frame", 1)
        lines.append(
            f"| {row['name']} | {row['steps']} x {row['batch_size']}{f' x {k}' if k > 1 else ''} | "
            f"{fmt(row['train_s_mean'], row['train_s_se'])} | "
            f"{fmt(row['samples_per_s_mean'], row['samples_per_s_se'])} | "
            f"{'-' if data is None or data != data else f'{data:.0%}'} | {row['eval_s_mean']:.0f} | "
            f"{'-' if l1 is None or l1 != l1 else f'{l1:.3f}'} |"
        )
    diagnosed = [row for row in results["methods"] if row.get("diagnose")]
    if diagnosed:
        first = diagnosed[0]["diagnose"]
        lines += [
            "",
            f"`plato-diagnose`, {first['episodes_per_task']} episodes per task and seed, averaged over tasks "
            + ("and seeds" if first["seeds"] == preset["seeds"] else f"and seeds {first['seeds']}")
            + ": success with the prior's z (what `lerobot-eval` measures, on other start states) and "
            "with the posterior's z of the goal demo's interaction (a gap: a weak prior); the mean speed of "
            "the robot (Block2D's ego, the Panda's end-effector) in the rollouts against the goal demos', over "
            "the episode, over its first 5 frames in contact with the object, and its slowest over the 5 frames "
            "before that contact (the scripted reach stops by the object before it acts; a policy that glides in "
            "keeps its cruising speed).",
            "",
            f"| method | success, prior z (%) | success, posterior z (%) | robot speed ({first['unit']}/s) | "
            f"goal demos ({first['unit']}/s) | robot at contact | goal demos at contact | robot before contact | "
            "goal demos before contact |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for row in diagnosed:
            d = row["diagnose"]
            measured = (
                "-" if d.get(key) is None else f"{d[key]:.1f}"
                for key in (
                    "posterior_success",
                    "robot_contact_speed",
                    "demo_contact_speed",
                    "robot_approach_speed",
                    "demo_approach_speed",
                )
            )
            posterior, at_contact, demo_at_contact, before, demo_before = measured
            lines.append(
                f"| {row['name']} | {d['prior_success']:.1f} | {posterior} | {d['robot_speed']:.1f} | "
                f"{d['demo_speed']:.1f} | {at_contact} | {demo_at_contact} | {before} | {demo_before} |"
            )
    if merged := results.get("merged_from"):
        lines += [
            "",
            "Merged from "
            + "; ".join(f"`{part['file']}` (seeds {part['seeds']})" for part in merged)
            + " (`benchmarks/merge_results.py`): the success cells over every seed; the time and speed "
            "columns are the parts' means weighted by their seeds, without std-errors.",
        ]
    if copy_l1 is not None:
        lines += [
            "",
            f"Copy baseline (the previous action held) on the training play: normalised L1 {copy_l1:.3f}. "
            "A policy whose training L1 is near it has learned little beyond copying.",
        ]
    if any(row["method"] == "gc_act" for row in results["methods"]):
        lines += [
            "",
            "GC-ACT's L1 is ACT's own `l1_loss`, over its whole action chunk (the next 20 frames), not one "
            "frame; GC-Diffusion logs only its denoising loss. One sample: a window of frames for our policies, "
            "one frame with its action chunk for ACT and Diffusion Policy.",
        ]
    lines += ["", "Settings beyond the defaults (`--policy.*`):", ""]
    lines += [
        f"- {row['name']}: " + (" ".join(f"`{f}`" for f in row.get("policy_flags", [])) or "defaults")
        for row in results["methods"]
    ]
    return "\n".join(lines) + "\n"


def write_all(results: dict, out: Path) -> dict[str, Path]:
    out = Path(out)
    paths = {"md": out / "results.md", "csv": out / "results.csv", "json": out / "results.json"}
    paths["md"].write_text(markdown(results))
    paths["json"].write_text(json.dumps(results, indent=2, default=float))
    with open(paths["csv"], "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(
            [
                "world",
                "method",
                "task",
                "success_mean",
                "success_se",
                "n_seeds",
                "n_episodes",
                "paper_mean",
                "paper_se",
                "train_s_mean",
                "samples_per_s_mean",
            ]
        )
        for row in results["methods"]:
            for task in results["tasks"]:
                v = row["tasks"][task]
                writer.writerow(
                    [
                        results["world"],
                        row["method"],
                        task,
                        _num(v["mean"]),
                        _num(v["se"]),
                        v["n_seeds"],
                        v["n_episodes"],
                        _num(v["paper_mean"]),
                        _num(v["paper_se"]),
                        _num(row["train_s_mean"]),
                        _num(row["samples_per_s_mean"]),
                    ]
                )
    paths["bars"] = bar_chart(results, out / "success_bars.png")
    return paths


def _num(value) -> str:
    return "" if value is None or value != value else f"{value:.3f}"


def bar_chart(results: dict, path: Path) -> Path:
    """Grouped bars: x = task, one bar per method (error bar = std-err), paper values as diamonds."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks, titles, rows = results["tasks"], results["titles"], results["methods"]
    width = 0.8 / max(len(rows), 1)
    x = np.arange(len(tasks))
    fig, ax = plt.subplots(figsize=(max(6.0, 1.3 * len(tasks) + 2), 3.8))
    colours = plt.get_cmap("tab10")
    for i, row in enumerate(rows):
        offset = x - 0.4 + width * (i + 0.5)
        means = [row["tasks"][t]["mean"] for t in tasks]
        errors = [row["tasks"][t]["se"] or 0.0 for t in tasks]
        ax.bar(offset, means, width, yerr=errors, capsize=2, color=colours(i), label=row["name"])
        paper = [row["tasks"][t]["paper_mean"] for t in tasks]
        if any(p is not None for p in paper):
            ax.scatter(
                offset,
                [np.nan if p is None else p for p in paper],
                marker="D",
                s=14,
                color="black",
                zorder=3,
                label="paper" if i == 0 else None,
            )
    ax.set_xticks(x, titles)
    ax.set_ylim(0, 105)
    ax.set_ylabel("success %")
    ax.set_title(f"{results['world']}: success per task ({results['preset']['name']} preset; diamonds: paper)")
    ax.legend(fontsize=8, ncol=min(len(rows) + 1, 6), loc="upper center", bbox_to_anchor=(0.5, -0.1))
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path

"""One method trained on variants of the same play, side by side: a table from several ``plato-benchmark`` folders.

Each folder is a finished benchmark of the same world, preset and seeds that differs in one setting
of the data, such as ``--segmentation motion`` or ``--false-contact 8``. Each gives one row per
method, named by its label. The paper's row of that method follows.

    python benchmarks/variants_table.py --method plato --variant "contact=outputs/b2_contact" \\
        --variant "motion=outputs/b2_motion" --out docs/results/block2d_cpu_motion_segmentation.json

Prints the markdown table (success % per task, mean (std-err) over seeds, and the average) and writes
``--out`` (JSON: every row with its per-seed numbers and the settings of its folder).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from plato_lerobot.benchmark.results import fmt


def variant(label: str, folder: Path, method: str) -> dict:
    """The row of ``method`` in the folder's results.json, with the folder's data settings."""
    results = json.loads((folder / "results.json").read_text())
    rows = {row["method"]: row for row in results["methods"]}
    if method not in rows:
        raise SystemExit(f"{folder}/results.json has no {method} row (it has {sorted(rows)})")
    preset = results["preset"]
    return {
        "label": label,
        "folder": str(folder),
        "world": results["world"],
        "tasks": results["tasks"],
        "titles": results["titles"],
        "preset": preset,
        "row": rows[method],
    }


def check_comparable(variants: list[dict]) -> None:
    """Same world, tasks, seeds, budget and evaluation: only the data may differ."""
    first = variants[0]
    same = ("steps", "batch_size", "windows_per_frame", "optimizer_lr", "episodes_per_task", "hours_of_play")
    for other in variants[1:]:
        if other["world"] != first["world"] or other["tasks"] != first["tasks"]:
            raise SystemExit(f"{other['folder']} is another world or task list than {first['folder']}")
        for key in same:
            if other["preset"].get(key) != first["preset"].get(key):
                raise SystemExit(
                    f"{other['folder']} has {key} {other['preset'].get(key)} against "
                    f"{first['preset'].get(key)} in {first['folder']}: not the same budget"
                )


def markdown(variants: list[dict], method_name: str) -> str:
    first = variants[0]
    tasks, titles = first["tasks"], first["titles"]
    lines = ["| variant | seeds | " + " | ".join(titles) + " | avg |", "|---|---|" + "---|" * (len(tasks) + 1)]
    for v in variants:
        cells = [fmt(v["row"]["tasks"][t]["mean"], v["row"]["tasks"][t]["se"]) for t in tasks]
        lines.append(
            f"| {method_name} ({v['label']}) | {', '.join(map(str, v['row']['seeds']))} | "
            + " | ".join(cells)
            + f" | {fmt(v['row']['average'], None)} |"
        )
    paper = [first["row"]["tasks"][t]["paper_mean"] for t in tasks]
    if all(value is not None for value in paper):
        lines.append(
            f"| {method_name} (paper) | - | "
            + " | ".join(f"{value:.1f}" for value in paper)
            + f" | {sum(paper) / len(paper):.1f} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--method", default="plato")
    parser.add_argument("--variant", action="append", required=True, metavar="LABEL=FOLDER")
    parser.add_argument("--out", type=Path, required=True, help="the JSON file to write")
    args = parser.parse_args(argv)
    variants = [
        variant(label, Path(folder), args.method) for label, _, folder in (text.partition("=") for text in args.variant)
    ]
    check_comparable(variants)
    table = markdown(variants, variants[0]["row"]["name"])
    args.out.write_text(json.dumps({"method": args.method, "variants": variants}, indent=1) + "\n")
    print(table)


if __name__ == "__main__":
    main()

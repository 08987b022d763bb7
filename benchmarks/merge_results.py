"""One results table from ``plato-benchmark`` runs of the same benchmark on disjoint seeds.

A 3-seed table in a slow world is often run a seed or two at a time, in other output folders or
sessions. This writes the table those runs make together, as ``plato-benchmark`` would have written
it over all the seeds (results.md / .csv / .json and success_bars.png), and refuses parts that are not
one benchmark: another world, preset, budget, policy flags, or play (the copy-baseline L1 differs).

    python benchmarks/merge_results.py docs/results/block3d_platforms_cpu.json \\
        outputs/block3d_platforms_cpu/results.json --out outputs/block3d_platforms_cpu_merged
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from plato_lerobot.benchmark.results import MergeError, markdown, merge, write_all


def read_results(path: Path) -> dict:
    """A ``plato-benchmark`` results.json, or a MergeError that names the file and what it is not."""
    try:
        results = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as error:
        raise MergeError(f"cannot read {path}: {error}") from None
    if not isinstance(results, dict) or not {"world", "tasks", "preset", "methods"} <= set(results):
        raise MergeError(
            f"{path} is not a plato-benchmark results.json (no world / tasks / preset / methods); "
            "give the results.json of each benchmark folder"
        )
    return results


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("parts", type=Path, nargs="+", help="results.json files of the same benchmark")
    parser.add_argument("--out", type=Path, required=True, help="folder for the merged results.* files")
    args = parser.parse_args(argv)
    try:
        merged = merge([(str(path), read_results(path)) for path in args.parts])
    except MergeError as error:
        raise SystemExit(f"merge_results: {error}") from None
    args.out.mkdir(parents=True, exist_ok=True)
    paths = write_all(merged, args.out)
    print(markdown(merged))
    print("written: " + ", ".join(str(path) for path in paths.values()))


if __name__ == "__main__":
    main()

"""Does a latent policy's posterior tell the primitives apart? Per primitive, the 5-NN recall of
checkpoints' posterior means over the interactions of a segmented play (the benchmark's
``latents_tsne.json`` number, for checkpoints trained outside a benchmark, e.g. an ablation's).

    python benchmarks/latent_recall.py --dataset B/data/heldout_segmented \\
        plato=B/runs/plato/seed0/train/checkpoints/last/pretrained_model \\
        plato+residual_pose=B/runs/plato+residual_pose/seed0/train/checkpoints/last/pretrained_model [--out F.json]

Each interaction gives PLATO's tau^(i) window (H frames from the start of its soft boundary), the
same windows for every checkpoint; recall is leave-one-out, in the standardised z space.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

import lerobot_policy_plato  # noqa: F401  (registers the policy types)
from plato_lerobot.benchmark.latents import heldout_windows, posterior_latents, primitive_recall, recall_table


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("checkpoints", nargs="+", metavar="NAME=CHECKPOINT", help="a pretrained_model folder each")
    parser.add_argument("--dataset", type=Path, required=True, help="a segmented play (held-out, ideally)")
    parser.add_argument("--max-points", type=int, default=400, help="interactions drawn at most (seeded)")
    parser.add_argument("--horizon", type=int, default=20, help="window length (PLATO's H of the world)")
    parser.add_argument("--soft-boundary", type=int, default=10, help="frames before contact in the window")
    parser.add_argument("--out", type=Path, help="write the table as JSON too")
    args = parser.parse_args(argv)
    if bad := [c for c in args.checkpoints if "=" not in c]:
        parser.error(f"give each checkpoint as NAME=PATH: {bad}")
    checkpoints = dict(c.split("=", 1) for c in args.checkpoints)
    if not (args.dataset / "meta" / "info.json").exists():
        parser.error(f"--dataset {args.dataset} is not a LeRobotDataset root (no meta/info.json)")
    if missing := [p for p in checkpoints.values() if not (Path(p) / "config.json").exists()]:
        parser.error(f"not a pretrained_model folder (no config.json): {missing}")
    frames, window, labels = heldout_windows(args.dataset, args.horizon, args.soft_boundary, args.max_points)
    kinds, counts = np.unique(labels, return_counts=True)
    recall = {name: primitive_recall(posterior_latents(Path(path), frames, window), labels)
              for name, path in checkpoints.items()}  # fmt: skip
    print("| primitive | interactions | " + " | ".join(checkpoints) + " |")
    print("|---|---|" + "---|" * len(checkpoints))
    for kind, count in zip(kinds, counts, strict=True):
        print(f"| {kind} | {count} | " + " | ".join(f"{100 * recall[n][kind]:.0f} %" for n in checkpoints) + " |")
    print(
        "| mean over primitives | | "
        + " | ".join(f"{100 * np.mean(list(r.values())):.0f} %" for r in recall.values())
        + " |"
    )
    if args.out:
        args.out.write_text(json.dumps(recall_table(labels, recall), indent=1))


if __name__ == "__main__":
    main()

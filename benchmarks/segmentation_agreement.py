"""How well segmentation without a contact sensor (``plato-segment --from-motion``) agrees with contact.

For every raw play dataset given, both segmentations are computed exactly as ``plato-segment``
does (``datasets/segment.py``): once from the recorded ``contact`` column, once from the world's
``tracked_contact`` (the robot's state and the tracked object state), optionally after adding a
tracker's noise to the object state (``--noise``, in the world's length unit, the same per-entry
noise as ``plato-segment --object-noise-std`` and ``--env.object_noise_std``). Contact
segmentation is the reference; the noise never touches it.

Reported per dataset and noise level, over interaction frames (phase 1):

- frame IoU, recall and precision;
- interactions: the reference's, the tracked ones, and how many pair up one-to-one (greedy by
  overlap, within an episode);
- median |start offset| and |end offset| of the matched pairs, in frames (10 Hz), and the median
  signed offsets (positive: the tracked interaction starts or ends later).

    python benchmarks/segmentation_agreement.py RAW [RAW ...] --noise 0 5 --out agreement.json
    python benchmarks/segmentation_agreement.py --table agreement.json   # the markdown table again

A dataset's world is its ``robot_type``; ``--noise`` values above 1 are read in px for Block2D
and mm for the Panda worlds (``--noise 0 5`` means 5 px or 5 mm).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from lerobot.datasets import LeRobotDataset

from plato_lerobot.datasets.segment import (
    SegmentationParams,
    add_tracker_noise,
    read_raw_play,
    segment,
    tracked_contact,
)
from plato_lerobot.features import PHASE, PHASE_INTERACTION
from plato_lerobot.worlds.registry import WORLDS

METRES_PER_MM = 1e-3


def noise_in_world_units(world: str, noise: float) -> float:
    """``--noise`` 5 is 5 px in Block2D and 5 mm (0.005 m) in the Panda worlds."""
    return noise * METRES_PER_MM if WORLDS[world].length_unit == "m" else noise


def interaction_frames(contact: np.ndarray, offsets: np.ndarray, params: SegmentationParams):
    """Phase-1 mask and the kept interactions of a raw contact bit (the goals' rng is irrelevant here)."""
    result = segment(contact, offsets, params, np.random.default_rng(0))
    return result.columns[PHASE] == PHASE_INTERACTION, result.interactions


def match_interactions(reference, tracked) -> list[tuple[int, int]]:
    """One-to-one pairs (reference k, tracked j) of overlapping interactions, largest overlap first."""
    pairs = []
    for k in range(len(reference)):
        same = np.flatnonzero(tracked.episode == reference.episode[k])
        overlap = np.minimum(tracked.ce[same], reference.ce[k]) - np.maximum(tracked.cs[same], reference.cs[k])
        pairs += [(int(o), k, int(j)) for o, j in zip(overlap, same, strict=True) if o > 0]
    used_k, used_j, matched = set(), set(), []
    for _, k, j in sorted(pairs, reverse=True):
        if k not in used_k and j not in used_j:
            used_k.add(k), used_j.add(j)
            matched.append((k, j))
    return matched


def agreement(root: Path, noise: float, seed: int = 0) -> dict:
    """Both segmentations of one raw dataset and how they agree (module docstring)."""
    dataset = LeRobotDataset(f"local/{root.name}", root=root)
    world = dataset.meta.robot_type
    raw = read_raw_play(dataset, from_motion=False)
    params = SegmentationParams(max_interaction_length=WORLDS[world].max_interaction_length)
    reference, reference_runs = interaction_frames(raw.contact, raw.offsets, params)
    if noise > 0:
        raw.env_state = add_tracker_noise(
            raw.env_state, world, noise_in_world_units(world, noise), 0.0, np.random.default_rng([seed, 1])
        )
    tracked, tracked_runs = interaction_frames(tracked_contact(raw, world), raw.offsets, params)
    both, either = int((reference & tracked).sum()), int((reference | tracked).sum())
    matched = match_interactions(reference_runs, tracked_runs)
    start = np.array([tracked_runs.cs[j] - reference_runs.cs[k] for k, j in matched])
    end = np.array([tracked_runs.ce[j] - reference_runs.ce[k] for k, j in matched])
    median = lambda values: float(np.median(values)) if len(values) else float("nan")  # noqa: E731
    return {
        "dataset": root.name, "world": world, "episodes": len(raw.offsets) - 1, "frames": int(raw.offsets[-1]),
        "noise": noise, "noise_unit": "px" if WORLDS[world].length_unit == "px" else "mm",
        "iou": both / max(either, 1), "recall": both / max(int(reference.sum()), 1),
        "precision": both / max(int(tracked.sum()), 1),
        "contact_interactions": len(reference_runs), "tracked_interactions": len(tracked_runs), "matched": len(matched),
        "median_abs_start_offset": median(np.abs(start)), "median_abs_end_offset": median(np.abs(end)),
        "median_start_offset": median(start), "median_end_offset": median(end),
    }  # fmt: skip


def table(rows: list[dict]) -> str:
    """The markdown table of ``rows``."""
    lines = [
        "| world | recording | noise | frame IoU | recall | precision | interactions (contact / tracked / matched) "
        "| median abs start / end offset (frames) | median start / end offset |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {WORLDS[r['world']].title} | {r['dataset']} ({r['episodes']} ep.) | {r['noise']:g} {r['noise_unit']} "
            f"| {r['iou']:.3f} | {r['recall']:.3f} | {r['precision']:.3f} "
            f"| {r['contact_interactions']} / {r['tracked_interactions']} / {r['matched']} "
            f"| {r['median_abs_start_offset']:.1f} / {r['median_abs_end_offset']:.1f} "
            f"| {r['median_start_offset']:+.1f} / {r['median_end_offset']:+.1f} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("raw", nargs="*", type=Path, help="raw play datasets (plato-record --root folders)")
    parser.add_argument("--noise", type=float, nargs="+", default=[0.0], help="tracker noise std(s), px or mm")
    parser.add_argument("--seed", type=int, default=0, help="seed of the tracker noise")
    parser.add_argument("--out", type=Path, help="write the rows as JSON here")
    parser.add_argument("--table", type=Path, help="print the table of a JSON file written by --out, and stop")
    args = parser.parse_args(argv)
    if args.table:
        print(table(json.loads(args.table.read_text())["rows"]))
        return
    if not args.raw:
        parser.error("give at least one raw play dataset, or --table FILE")
    rows = [agreement(root, noise, args.seed) for root in args.raw for noise in args.noise]
    if args.out:
        args.out.write_text(json.dumps({"noise_seed": args.seed, "rows": rows}, indent=1) + "\n")
    print(table(rows))


if __name__ == "__main__":
    main()

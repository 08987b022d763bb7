"""Where the training goals fall against the contacts: per primitive, the share of goals drawn mid-contact.

A hindsight goal drawn inside a contact run shows the object caught mid-motion while the window's
labels still push on (a block halfway up a lift whose waypoint is still above it). This counts, on a
segmented play, how many of each sampler's goals do that: PLATO's interaction windows (per primitive
of the interaction) and Play-LMP's / Play-GCBC's fixed-H windows (per primitive of the goal frame),
and how far before the contact's end they fall. ``--policy.mid_contact_goal=contact_end`` moves them to
the contact's end, ``stage_end`` to its last label switch (docs/notes.md, "Goals caught mid-contact").

    python benchmarks/goal_timing.py --dataset B/data/play_segmented [--horizon 20] [--soft-boundary 10]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from plato_lerobot.benchmark.latents import primitive_labels
from plato_lerobot.policies.common.sampler import InteractionSampler, PlayFrames, WindowSampler


def mid_contact(frames: PlayFrames, goal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per goal frame: is it inside a contact run, and how many frames before the run's end it lies
    (the move ``mid_contact_goal=contact_end`` makes; a goal in a contact that ends the episode stays put)."""
    moved_to = frames.goal_frames("contact_end")[goal]
    return moved_to != goal, moved_to - goal


def table(name: str, labels: np.ndarray, inside: np.ndarray, before: np.ndarray) -> dict:
    print(f"\n{name}: goals drawn inside a contact, per primitive")
    print("| primitive | goals drawn | mid-contact | median frames before the contact's end |")
    print("|---|---|---|---|")
    rows = {}
    for kind in np.unique(labels):
        mine = labels == kind
        share, gap = inside[mine].mean(), np.median(before[mine & inside]) if (mine & inside).any() else None
        rows[str(kind)] = {"draws": int(mine.sum()), "mid_contact": float(share), "median_frames_before_end": gap}
        print(f"| {kind} | {mine.sum()} | {100 * share:.1f} % | {'-' if gap is None else f'{gap:.0f}'} |")
    print(f"| all | {len(labels)} | {100 * inside.mean():.1f} % | |")
    return {"all": float(inside.mean()), "per_primitive": rows}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--dataset", type=Path, required=True, help="a segmented play (plato-segment's output)")
    parser.add_argument("--horizon", type=int, default=20, help="H of the world's configs")
    parser.add_argument("--soft-boundary", type=int, default=None, help="PLATO's S (default H / 2)")
    parser.add_argument("--draws", type=int, default=200_000)
    parser.add_argument("--out", type=Path, help="write the tables as JSON too")
    args = parser.parse_args(argv)
    if not (args.dataset / "meta" / "info.json").exists():
        parser.error(f"--dataset {args.dataset} is not a LeRobotDataset root (no meta/info.json)")
    soft = args.horizon // 2 if args.soft_boundary is None else args.soft_boundary
    frames = PlayFrames.from_root(
        args.dataset, json.loads((args.dataset / "meta" / "info.json").read_text())["features"]
    )
    labels = primitive_labels(args.dataset)
    rng = np.random.default_rng(0)
    plato = InteractionSampler(frames, args.horizon, soft, soft, "released_code")
    draw = plato.sample(rng, args.draws)
    interaction_frame = plato.table["base"][draw.interaction] + plato.table["cs"][draw.interaction]
    report = {
        "plato": table(
            "PLATO (released goal: the window's last frame)", labels[interaction_frame], *mid_contact(frames, draw.goal)
        )
    }
    windows = WindowSampler(frames, args.horizon, "released_code").sample(rng, args.draws)
    report["windows"] = table(
        "Play-LMP / Play-GCBC windows (goal: the window's last frame; primitive of that frame)",
        labels[windows.goal],
        *mid_contact(frames, windows.goal),
    )
    if args.out:
        args.out.write_text(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()

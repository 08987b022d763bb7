"""Block2D spin spikes: how often the block's angular velocity jumps, and what the robot was doing.

Dataset checkers (lerobot-doctor) flag ``observation.environment_state`` angular velocities of
20+ rad/s in Block2D play. This measures them on a recorded dataset and sorts each large spike by
its likely cause, so the explanation in docs/reference.md ("Block2D world", spin spikes) can be
checked on any recording:

* the step's angle change (a real rotation, or only a velocity reading?),
* the robot touching the block at that step or the one before (a kinematic strike),
* a tether released in the two steps before,
* the block below the lowest ledge (on the floor).

Run: ``python benchmarks/spin_spikes.py --dataset outputs/bench_cpu/data/play``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from plato_lerobot import features
from plato_lerobot.worlds.block2d.constants import LEDGES
from plato_lerobot.worlds.registry import WORLDS


def load_columns(root: Path) -> dict[str, np.ndarray]:
    files = sorted((root / "data").glob("*/*.parquet"))
    if not files:
        raise SystemExit(f"{root} holds no data/*/*.parquet: pass the root of a recorded Block2D LeRobotDataset.")
    table = pa.concat_tables([pq.read_table(f) for f in files])
    stack = lambda key: np.stack(table[key].to_numpy(zero_copy_only=False))  # noqa: E731
    return {
        "object": stack(features.OBS_ENV_STATE),
        "robot": stack(features.OBS_STATE),
        "contact": table[features.CONTACT].to_numpy(),
        "episode": table["episode_index"].to_numpy(),
    }


def spikes(columns: dict[str, np.ndarray], threshold: float) -> dict:
    names = WORLDS["block2d"].environment_state_names
    obj, robot, episode = columns["object"], columns["robot"], columns["episode"]
    spin, angle, y = (obj[:, names.index(n)] for n in ("angular_velocity", "angle", "y"))
    grab = robot[:, WORLDS["block2d"].agent_pos_names.index("grab")]
    big = np.flatnonzero(np.abs(spin) > threshold)
    big = big[(big >= 2) & (big + 1 < len(spin))]
    big = big[
        (episode[big - 2] == episode[big]) & (episode[big + 1] == episode[big])
    ]  # whole neighbourhood in one episode
    turn = np.abs((angle[big] - angle[big - 1] + np.pi) % (2 * np.pi) - np.pi)
    touched = columns["contact"][big] | columns["contact"][big - 1]
    released = (np.maximum(grab[big - 2], grab[big - 1]) > 0.5) & (grab[big] < 0.5)
    on_floor = y[big] < min(start[1] for start, _ in LEDGES)
    return {
        "frames": len(spin),
        "episodes": int(len(np.unique(episode))),
        "std": float(spin.std()),
        "max": float(np.abs(spin).max()),
        "above": {
            t: (int((np.abs(spin) > t).sum()), int(len(np.unique(episode[np.abs(spin) > t])))) for t in (2, 5, 10, 20)
        },
        "spikes": len(big),
        "median_turn": float(np.median(turn)) if len(big) else 0.0,
        "median_next": float(np.median(np.abs(spin[big + 1]))) if len(big) else 0.0,
        "touched": int(touched.sum()),
        "released": int(released.sum()),
        "on_floor": int(on_floor.sum()),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--dataset", type=Path, required=True, help="root of a recorded Block2D LeRobotDataset")
    parser.add_argument("--threshold", type=float, default=10.0, help="rad/s above which a frame is a spike")
    args = parser.parse_args()
    s = spikes(load_columns(args.dataset), args.threshold)
    print(
        f"{s['frames']} frames, {s['episodes']} episodes; angular velocity std {s['std']:.2f}, max |w| {s['max']:.1f} rad/s"
    )
    for t, (n, e) in s["above"].items():
        print(f"  |w| > {t:>2} rad/s: {n:>6} frames ({100 * n / s['frames']:.2f} %) in {e} episodes")
    print(
        f"{s['spikes']} spikes above {args.threshold} rad/s: median angle change in that step {s['median_turn']:.2f} rad, "
        f"median |w| the step after {s['median_next']:.1f} rad/s;\n  robot touching the block {s['touched']}, "
        f"tether released within 2 steps {s['released']}, block on the floor {s['on_floor']}"
    )


if __name__ == "__main__":
    main()

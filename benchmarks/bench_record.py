"""Recording throughput: simulation vs LeRobot writing, one process.

    python benchmarks/bench_record.py [--episodes 20]

Splits ``plato-record``'s time into playing (world + demonstrator + ``add_frame``) and
``save_episode``, and times ``save_episode``'s ``embed_images`` share, which LeRobot 0.6.1 runs
even for datasets without images.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from plato_lerobot.datasets import record


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=20)
    args = parser.parse_args()
    import lerobot.datasets.dataset_writer as writer

    embed_time = [0.0]
    embed = writer.embed_images

    def timed_embed(dataset):  # measurement only: wraps, never replaces, LeRobot's function
        start = time.perf_counter()
        result = embed(dataset)
        embed_time[0] += time.perf_counter() - start
        return result

    writer.embed_images = timed_embed
    with tempfile.TemporaryDirectory() as tmp:
        env = record.make_world("block2d")
        dataset = record.open_dataset("local/bench", Path(tmp) / "play", "block2d", env, video=False, resume=False)
        play_time = save_time = frames = 0.0
        for episode in range(args.episodes):
            player = record.make_player("scripted", "block2d", env, np.random.default_rng([0, episode]))
            start = time.perf_counter()
            n, _, _ = record.record_episode(env, player, dataset, episode, video=False, max_steps=2000)
            play_time += time.perf_counter() - start
            start = time.perf_counter()
            dataset.save_episode()
            save_time += time.perf_counter() - start
            frames += n
        dataset.finalize()
    total = play_time + save_time
    print(f"{int(frames)} frames in {args.episodes} episodes")
    print(f"play (world + demonstrator + add_frame): {frames / play_time:,.0f} frames/s")
    print(f"save_episode: {frames / save_time:,.0f} frames/s ({embed_time[0] / save_time:.0%} of it in embed_images)")
    print(f"end to end: {frames / total:,.0f} frames/s")


if __name__ == "__main__":
    main()

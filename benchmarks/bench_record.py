"""Recording throughput: simulation vs writing, one process, both episode writers.

    python benchmarks/bench_record.py [--episodes 20]

Splits ``plato-record``'s time into playing (world + demonstrator + ``add_frame``) and saving, for
``plato-record``'s ``ImagelessEpisodeWriter`` and for LeRobot's own ``save_episode`` (whose
``embed_images`` share is timed: LeRobot 0.6.1 runs it even for datasets without images). Both
record the same episodes, alternating, so machine load hits them alike.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from plato_lerobot.datasets import record, record_sources
from plato_lerobot.datasets.writer import ImagelessEpisodeWriter

WRITERS = {"ImagelessEpisodeWriter": ImagelessEpisodeWriter, "LeRobot save_episode": lambda dataset: dataset}


def time_embed_images() -> list[float]:
    """Accumulate the seconds LeRobot's writer spends in ``embed_images`` (wraps, never replaces, it)."""
    import lerobot.datasets.dataset_writer as writer

    seconds, embed = [0.0], writer.embed_images

    def timed_embed(dataset):
        start = time.perf_counter()
        result = embed(dataset)
        seconds[0] += time.perf_counter() - start
        return result

    writer.embed_images = timed_embed
    return seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=20)
    args = parser.parse_args()
    embed_seconds = time_embed_images()
    totals = {name: {"play": 0.0, "save": 0.0, "frames": 0} for name in WRITERS}
    with tempfile.TemporaryDirectory() as tmp:
        env = record_sources.make_world("block2d")
        savers = {}
        for name, make in WRITERS.items():
            dataset = record.open_dataset("local/bench", Path(tmp) / name, "block2d", env, video=False, resume=False)
            savers[name] = (dataset, make(dataset))
        for episode in range(args.episodes):
            for name, (dataset, saver) in savers.items():
                player = record_sources.make_player("scripted", "block2d", env, np.random.default_rng([0, episode]))
                start = time.perf_counter()
                frames, _, _ = record.record_episode(env, player, dataset, episode, video=False, max_steps=2000)
                middle = time.perf_counter()
                saver.save_episode()
                totals[name]["play"] += middle - start
                totals[name]["save"] += time.perf_counter() - middle
                totals[name]["frames"] += frames
        for _, saver in savers.values():
            saver.finalize()
    frames = totals["LeRobot save_episode"]["frames"]
    print(f"{frames} frames in {args.episodes} episodes, per writer")
    for name, t in totals.items():
        embed = f" ({embed_seconds[0] / t['save']:.0%} of it in embed_images)" if name.startswith("LeRobot") else ""
        print(
            f"{name}:\n  play (world + demonstrator + add_frame): {frames / t['play']:,.0f} frames/s\n"
            f"  save: {frames / t['save']:,.0f} frames/s{embed}\n"
            f"  end to end: {frames / (t['play'] + t['save']):,.0f} frames/s"
        )


if __name__ == "__main__":
    main()

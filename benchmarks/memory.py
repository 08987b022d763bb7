"""Peak memory of the data commands at several play lengths: plato-record, plato-segment, a short training.

Each command runs as a user would run it; its peak resident memory is the largest sum of RSS over
the command and all its child processes (sampled every 0.2 s with psutil), so worker processes
count. The play is recorded fresh for every length, in one process, then segmented, then trained
for a few steps (``lerobot-train --policy.type=plato``: the in-memory window sampler is built from
the whole segmented dataset when training starts).

    python benchmarks/memory.py --world block2d --hours 1 15 --out /tmp/memory.json
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil

BIN = Path(sys.executable).parent


def peak_rss(command: list[str], env: dict, log: Path) -> tuple[float, float]:
    """Run ``command`` (its output to ``log``: a pipe nobody reads would stall its progress bars);
    its peak summed RSS over the process tree (MB) and its wall time (s)."""
    started = time.perf_counter()
    with open(log, "w") as output:
        process = subprocess.Popen(command, env=env, stdout=output, stderr=subprocess.STDOUT)
        root, peak = psutil.Process(process.pid), 0
        while process.poll() is None:
            try:
                tree = [root, *root.children(recursive=True)]
                peak = max(peak, sum(p.memory_info().rss for p in tree if p.is_running()))
            except psutil.Error:  # a child ended between listing and reading
                pass
            time.sleep(0.2)
    if process.returncode:
        raise SystemExit(f"{command[0]} failed (exit {process.returncode}):\n{log.read_text()[-3000:]}")
    return peak / 2**20, time.perf_counter() - started


def measure(world: str, hours: float, folder: Path, env: dict) -> dict:
    raw, segmented = folder / f"play_{hours:g}h", folder / f"play_{hours:g}h_segmented"
    repo = f"local/{world}_memory_{hours:g}h"
    record = [
        str(BIN / "plato-record"),
        "--world",
        world,
        "--hours",
        str(hours),
        "--root",
        str(raw),
        "--repo-id",
        repo,
        "--seed",
        "0",
    ]
    segment = [
        str(BIN / "plato-segment"),
        "--input",
        str(raw),
        "--input-repo-id",
        repo,
        "--output",
        str(segmented),
        "--output-repo-id",
        f"{repo}_segmented",
    ]
    train = [
        str(BIN / "lerobot-train"),
        f"--dataset.repo_id={repo}_segmented",
        f"--dataset.root={segmented}",
        "--policy.type=plato",
        "--policy.device=cpu",
        "--policy.push_to_hub=false",
        "--steps=20",
        "--batch_size=16",
        "--num_workers=0",
        "--save_checkpoint=false",
        "--wandb.enable=false",
        f"--output_dir={folder / f'train_{hours:g}h'}",
    ]
    row = {"world": world, "hours": hours}
    for name, command in (("record", record), ("segment", segment), ("train", train)):
        mb, seconds = peak_rss(command, env, folder / f"{name}_{hours:g}h.log")
        row[f"{name}_peak_mb"], row[f"{name}_s"] = round(mb), round(seconds, 1)
        print(f"  {world} {hours:g} h {name}: peak {mb:.0f} MB in {seconds:.0f} s", flush=True)
    info = json.loads((raw / "meta" / "info.json").read_text())
    row["frames"], row["episodes"] = info["total_frames"], info["total_episodes"]
    return row


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--world", default="block2d")
    parser.add_argument("--hours", type=float, nargs="+", default=[1.0, 15.0])
    parser.add_argument("--out", type=Path, required=True, help="the rows, as JSON")
    args = parser.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        env = {
            **os.environ,
            "HF_HUB_OFFLINE": "1",
            "HF_LEROBOT_HOME": f"{tmp}/lerobot",
            "HF_DATASETS_CACHE": f"{tmp}/cache",
        }
        for hours in args.hours:
            rows.append(measure(args.world, hours, Path(tmp), env))
            args.out.write_text(json.dumps(rows, indent=2))
    print(
        "| world | play (h) | frames | plato-record peak (MB) | plato-segment peak (MB) | lerobot-train start peak (MB) |"
    )
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['world']} | {r['hours']:g} | {r['frames']:,} | {r['record_peak_mb']} ({r['record_s']:.0f} s) | "
            f"{r['segment_peak_mb']} ({r['segment_s']:.0f} s) | {r['train_peak_mb']} ({r['train_s']:.0f} s) |"
        )


if __name__ == "__main__":
    main()

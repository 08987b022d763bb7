"""Training throughput of PLATO inside lerobot-train vs LeRobot's ACT, and select_action latency.

Both policies train on the same segmented Block2D dataset, on the same machine, in this one
run, through LeRobot's own CLI (so everything LeRobot does per step is counted). From the
training log:

* ``data_s``: LeRobot's data time (DataLoader + preprocessor), ``updt_s``: forward, backward
  and optimiser step; for PLATO, ``sample_s`` is the in-memory sampler inside ``forward``,
  counted here as data, not compute;
* samples/s = batch size / (data_s + updt_s).

The first log window is warm-up and is dropped. Then PLATO's ``select_action`` latency on one
core, batch 1, over whole 20-step plan cycles (replans included), with and without the
processors. Targets: PLATO data <= 30 % of step time, PLATO samples/s >= ACT's,
select_action < 1 ms.

    python benchmarks/bench_train.py [--root SEGMENTED --repo-id ID] [--batch-size 256 --steps 30]

Without ``--root`` it records and segments a small Block2D dataset in a temporary folder.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BIN = Path(sys.executable).parent
LOG_LINE = re.compile(
    r"step:\S+ .*?updt_s:(?P<updt>[\d.]+) data_s:(?P<data>[\d.]+).*?(?:sample_s:(?P<sample>[\d.]+))?$"
)


def run(args: list[str], env: dict) -> str:
    done = subprocess.run(args, capture_output=True, text=True, env=env)
    if done.returncode:
        raise RuntimeError(f"{args[:3]} failed:\n{done.stderr[-4000:]}")
    return done.stdout + done.stderr


def make_dataset(folder: Path, episodes: int, env: dict) -> tuple[Path, str]:
    raw, segmented = folder / "raw", folder / "segmented"
    run(
        [
            sys.executable,
            "-m",
            "plato_lerobot.scripts.plato_record",
            "--world",
            "block2d",
            "--episodes",
            str(episodes),
            "--root",
            str(raw),
            "--repo-id",
            "local/bench_raw",
            "--seed",
            "0",
        ],
        env,
    )
    run(
        [
            sys.executable,
            "-m",
            "plato_lerobot.scripts.plato_segment",
            "--input",
            str(raw),
            "--input-repo-id",
            "local/bench_raw",
            "--output",
            str(segmented),
            "--output-repo-id",
            "local/bench_segmented",
        ],
        env,
    )
    return segmented, "local/bench_segmented"


def train(policy: str, root: Path, repo_id: str, out: Path, args, env: dict) -> dict[str, float]:
    log = run(
        [
            str(BIN / "lerobot-train"),
            f"--policy.type={policy}",
            f"--dataset.repo_id={repo_id}",
            f"--dataset.root={root}",
            f"--policy.device={args.device}",
            "--policy.push_to_hub=false",
            f"--batch_size={args.batch_size}",
            f"--steps={args.steps}",
            f"--save_freq={args.steps}",
            f"--log_freq={args.log_freq}",
            f"--num_workers={args.num_workers}",
            f"--output_dir={out}",
        ],
        env,
    )
    windows = [m for line in log.splitlines() if (m := LOG_LINE.search(line))][1:]  # drop warm-up
    if not windows:
        raise RuntimeError(f"no training log lines for {policy}:\n{log[-2000:]}")
    mean = lambda key: sum(float(m[key] or 0.0) for m in windows) / len(windows)  # noqa: E731
    data, update, sample = mean("data"), mean("updt"), mean("sample")
    step = data + update
    return {
        "data_s": data + sample,
        "compute_s": update - sample,
        "step_s": step,
        "data_fraction": (data + sample) / step,
        "samples_per_s": args.batch_size / step,
    }


def select_action_latency(model: Path, steps: int = 2000) -> tuple[float, float]:
    """Mean microseconds per step of the policy alone and of pre-processor + policy + post-processor."""
    import torch
    from lerobot.policies.factory import get_policy_class, make_pre_post_processors

    import lerobot_policy_plato  # noqa: F401

    torch.set_num_threads(1)
    policy = get_policy_class("plato").from_pretrained(model)
    pre, post = make_pre_post_processors(policy.config, pretrained_path=str(model))
    raw = {
        "observation.state": torch.randn(1, 5),
        "observation.environment_state": torch.randn(1, 8),
        "observation.goal": torch.randn(1, 8),
    }
    batch = pre(dict(raw))
    timings = []
    for full in (False, True):
        policy.reset()
        for _ in range(40):  # warm-up
            policy.select_action(batch)
        started = time.perf_counter()
        for _ in range(steps):
            action = policy.select_action(pre(dict(raw)) if full else batch)
            if full:
                post(action)
        timings.append((time.perf_counter() - started) / steps * 1e6)
    return timings[0], timings[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--root", type=Path, help="segmented dataset (default: record a small one)")
    parser.add_argument("--repo-id", default="local/bench_segmented")
    parser.add_argument("--episodes", type=int, default=20, help="episodes to record without --root")
    parser.add_argument("--batch-size", type=int, default=256)
    parser.add_argument("--steps", type=int, default=30)
    parser.add_argument("--log-freq", type=int, default=5)
    parser.add_argument("--num-workers", type=int, default=0)
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--threads", default="1", help="OMP_NUM_THREADS of the training runs")
    args = parser.parse_args()
    env = {**os.environ, "OMP_NUM_THREADS": args.threads, "HF_HUB_OFFLINE": "1", "WANDB_MODE": "disabled"}
    with tempfile.TemporaryDirectory(prefix="plato-bench-") as tmp:
        folder = Path(tmp)
        env.setdefault("HF_LEROBOT_HOME", str(folder / "hf"))
        env.setdefault("HF_DATASETS_CACHE", str(folder / "datasets"))
        root, repo_id = (args.root, args.repo_id) if args.root else make_dataset(folder, args.episodes, env)
        results = {policy: train(policy, root, repo_id, folder / policy, args, env) for policy in ("plato", "act")}
        policy_us, pipeline_us = select_action_latency(folder / "plato" / "checkpoints" / "last" / "pretrained_model")
    print(f"batch {args.batch_size}, {args.steps} steps, device {args.device}, OMP_NUM_THREADS={args.threads}")
    print(f"{'policy':8} {'step s':>8} {'data s':>8} {'compute s':>10} {'data %':>7} {'samples/s':>10}")
    for policy, r in results.items():
        print(
            f"{policy:8} {r['step_s']:8.3f} {r['data_s']:8.3f} {r['compute_s']:10.3f} "
            f"{100 * r['data_fraction']:6.1f}% {r['samples_per_s']:10.0f}"
        )
    print(f"PLATO / ACT samples/s: {results['plato']['samples_per_s'] / results['act']['samples_per_s']:.2f}")
    print(f"PLATO select_action, 1 core, batch 1: {policy_us:.0f} us (policy), {pipeline_us:.0f} us (with processors)")


if __name__ == "__main__":
    main()

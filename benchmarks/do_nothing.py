"""Doing nothing must solve no task: the do-nothing policy over many evaluation resets of every task.

For every task and seed, ``reset(seed)`` makes the task's goal and restores its start; the world's
``still_action()`` (hold the robot where it is) is then sent until the episode ends, and success at
any step is recorded, exactly as ``lerobot-eval`` counts it. Alongside, the start itself is judged:
did the robot touch the object, did anything still move. A task that doing nothing can solve
inflates every method's success; the task reset (``PlayWorldEnv._draw_task_start``) redraws such
starts, and this script measures that it holds.

Each row is appended to ``--out`` (JSON lines) as it is measured, so an interrupted run keeps what
it did and a rerun skips it. ``--jobs`` runs tasks in parallel processes.

    python benchmarks/do_nothing.py --world block2d --seeds 1000 --out /tmp/do_nothing_block2d.jsonl --jobs 2
    python benchmarks/do_nothing.py --summarise /tmp/do_nothing_*.jsonl     # the markdown table
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import gymnasium as gym
from tqdm import tqdm

import plato_lerobot  # noqa: F401  (registers the gym ids)
from plato_lerobot import features as F
from plato_lerobot.scripts.arguments import non_negative, positive
from plato_lerobot.worlds.registry import WORLDS, world

FIRST_EVAL_SEED = 100_000  # plato-benchmark evaluates training seed k on seeds 100000 + k onwards


def do_nothing(env, seed: int) -> dict:
    """Reset ``env`` to ``seed``, judge the start, and do nothing until the episode ends."""
    env.reset(seed=seed)
    row = {"start_in_contact": env.unwrapped.in_contact(), "start_at_rest": env.unwrapped._at_rest()}
    terminated = truncated = False
    success = False
    while not (terminated or truncated):
        _, _, terminated, truncated, info = env.step(env.unwrapped.still_action())
        success |= bool(info[F.INFO_IS_SUCCESS])
    return {**row, "idle_success": success}


def measure(world_name: str, task: str, seeds: list[int], out: Path, episode=do_nothing) -> None:
    """One task's seeds, ``episode(env, seed)`` each, every row appended to ``out`` as soon as it is measured."""
    env = gym.make(world(world_name).gym_id, task=task, render_mode=None)
    with out.open("a") as handle:
        for seed in tqdm(seeds, desc=f"{world_name} {task}", leave=False):
            started = time.perf_counter()
            row = {
                "world": world_name,
                "task": task,
                "seed": seed,
                **episode(env, seed),
                "seconds": round(time.perf_counter() - started, 3),
            }
            handle.write(json.dumps(row) + "\n")
            handle.flush()
    env.close()


def gather(out: Path) -> set[tuple[str, str, int]]:
    """Append the per-task part files (of this run or an interrupted one) to ``out``; what it holds."""
    with out.open("a") as handle:
        for part in sorted(out.parent.glob(f"{out.stem}.*.part")):
            handle.write(part.read_text())
            part.unlink()
    return {(r["world"], r["task"], r["seed"]) for r in map(json.loads, out.read_text().splitlines()) if r}


def sweep_arguments(description: str, seeds: int, argv: list[str] | None) -> argparse.Namespace:
    """The command line of a sweep over a world's tasks and evaluation seeds (this script's and its kin's),
    checked before any process starts: counts above 0, and tasks the world has."""
    parser = argparse.ArgumentParser(description=description, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--world", required=True, choices=sorted(WORLDS))
    parser.add_argument("--seeds", type=positive(int), default=seeds, help="seeds per task")
    parser.add_argument("--first-seed", type=non_negative(int), default=FIRST_EVAL_SEED)
    parser.add_argument("--tasks", nargs="+", help="default: all of the world's tasks")
    parser.add_argument("--jobs", type=positive(int), default=1, help="tasks measured in parallel processes")
    parser.add_argument("--out", type=Path, required=True, help="JSON lines, appended; a rerun skips what is there")
    args = parser.parse_args(argv)
    known = list(world(args.world).tasks())
    if unknown := [task for task in args.tasks or [] if task not in known]:
        parser.error(f"--tasks {' '.join(unknown)}: {args.world} has the tasks {' '.join(known)}")
    return args


def main(argv: list[str] | None = None) -> None:
    args = sweep_arguments(__doc__, 1000, argv)
    sweep(args.world, args.tasks, range(args.first_seed, args.first_seed + args.seeds), args.jobs, args.out)
    summarise(args.out)


def sweep(world_name: str, tasks: list[str] | None, seeds: range, jobs: int, out: Path, episode=do_nothing) -> None:
    """``episode`` on every task (default: all of the world's) and seed not yet in ``out``, tasks in parallel."""
    tasks = tasks or list(world(world_name).tasks())
    done = gather(out)
    work = {task: [s for s in seeds if (world_name, task, s) not in done] for task in tasks}
    with ProcessPoolExecutor(max_workers=max(1, jobs)) as pool:  # one part file per task: no interleaved lines
        futures = [
            pool.submit(measure, world_name, task, todo, out.with_name(f"{out.stem}.{task}.part"), episode)
            for task, todo in work.items()
            if todo
        ]
        for future in futures:
            future.result()
    gather(out)


def read_rows(paths: list[Path]) -> list[dict]:
    """The rows of sweep result files (``--summarise``); a missing file is named, with the command that makes it."""
    if missing := [str(path) for path in paths if not path.is_file()]:
        raise SystemExit(f"--summarise: no such result file {' '.join(missing)} (a sweep's --out writes it)")
    return [json.loads(line) for path in paths for line in path.read_text().splitlines() if line]


def summarise(*paths: Path) -> None:
    """The per-task markdown table of one or more result files."""
    rows = read_rows(paths)
    print("| world | task | seeds | do-nothing successes | starts touching | starts moving | s per episode |")
    print("|---|---|---|---|---|---|---|")
    for key in dict.fromkeys((r["world"], r["task"]) for r in rows):
        mine = [r for r in rows if (r["world"], r["task"]) == key]
        count = lambda field, value=True, mine=mine: sum(r[field] is value for r in mine)  # noqa: E731
        print(
            f"| {key[0]} | {key[1]} | {len(mine)} | {count('idle_success')} | {count('start_in_contact')} | "
            f"{count('start_at_rest', False)} | {sum(r['seconds'] for r in mine) / len(mine):.2f} |"
        )


if __name__ == "__main__":
    if sys.argv[1:2] == ["--summarise"]:
        summarise(*map(Path, sys.argv[2:]))
    else:
        main()

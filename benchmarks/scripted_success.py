"""How often does the scripted demonstrator itself reach each evaluation goal, drawing its parameters afresh?

The evaluation goal of a task is what one scripted primitive left behind, from the episode's start
(``PlayWorldEnv._make_task_episode``). Replaying that goal demo succeeds by construction. This script
asks the harder question a policy faces: from the same start, the demonstrator draws the task's
primitive again (a feasible side and its random parameters, from a generator of its own), runs it
through ``env.step`` as a policy would, then holds still until the episode ends; success at any
step, as ``lerobot-eval`` counts it. Its rate is what an imitator of the play's distribution can
expect without reading the goal: the reference a task's policy success should be read against (a
task the demonstrator reaches 60 % of the time asks a policy to beat its teacher to score more).

Rows are appended to ``--out`` (JSON lines) as measured and a rerun skips them (``do_nothing.py``'s
sweep). ``--jobs`` runs tasks in parallel processes.

    python benchmarks/scripted_success.py --world block2d --seeds 200 --jobs 2 --out /tmp/scripted_block2d.jsonl
    python benchmarks/scripted_success.py --summarise /tmp/scripted_block2d.jsonl
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from do_nothing import read_rows, sweep, sweep_arguments

from plato_lerobot import features as F
from plato_lerobot.benchmark.diagnostics import RobotAxes, contact_speed
from plato_lerobot.worlds.registry import world

REDRAW_STREAM = 7  # the redraw's generator is seeded (seed, REDRAW_STREAM): never the goal's own draws


def scripted_redraw(env, seed: int) -> dict:
    """Reset to ``seed``, run a fresh draw of the task's primitive, then hold still; did it reach the goal?"""
    obs, _ = env.reset(seed=seed)
    world_env = env.unwrapped
    library = world_env.primitive_library()
    rng = np.random.default_rng([seed, REDRAW_STREAM])
    scene = library.Scene.from_obs(obs)
    choices = [c for c in library.feasible_choices(scene) if c.name in world_env.task_spec.primitive_names]
    primitive = library.make_primitive(scene, choices[rng.integers(len(choices))], rng, single=True)
    axes = RobotAxes.of(world(world_env.WORLD_NAME))
    success, terminated, truncated, speeds, contacts = False, False, False, [], []
    while not (terminated or truncated):
        action = primitive.act(library.Scene.from_obs(obs))
        obs, _, terminated, truncated, info = env.step(world_env.still_action() if action is None else action)
        success |= bool(info[F.INFO_IS_SUCCESS])
        speeds.append(float(axes.speed(obs[F.ENV_AGENT_POS])))
        contacts.append(bool(info[F.INFO_CONTACT]))
    return {
        "scripted_success": success,
        "steps": len(speeds),
        "goal_demo_length": len(world_env.goal_demo),
        "contact_frames": sum(contacts),
        "contact_speed": contact_speed(speeds, contacts),  # plato-diagnose's measure, in its unit
    }


def task_order(key: tuple[str, str]) -> tuple[str, int]:
    """(world, task) in the world's own task order, as the results tables list them."""
    return key[0], list(world(key[0]).tasks()).index(key[1])


def median_of(rows: list[dict], field: str, success: bool) -> str:
    values = [r[field] for r in rows if r["scripted_success"] is success and r[field] is not None]
    return f"{np.median(values):.0f}" if values else "-"


def summarise(*paths: Path) -> None:
    """Per task: the demonstrator's success with fresh draws (95 % binomial interval), and how the
    successes and the failures met the object (median contact frames, speed over the first contact frames)."""
    rows = read_rows(paths)
    print(
        "| world | task | seeds | scripted success (fresh draws) | 95 % interval | mean goal-demo length "
        "| contact frames: successes / failures | contact speed: successes / failures |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for key in sorted({(r["world"], r["task"]) for r in rows}, key=task_order):
        mine = [r for r in rows if (r["world"], r["task"]) == key]
        rate = np.mean([r["scripted_success"] for r in mine])
        half = 1.96 * np.sqrt(rate * (1 - rate) / len(mine))
        print(
            f"| {key[0]} | {key[1]} | {len(mine)} | {100 * rate:.1f} % | {100 * max(0, rate - half):.0f}-"
            f"{100 * min(1, rate + half):.0f} % | {np.mean([r['goal_demo_length'] for r in mine]):.0f} | "
            f"{median_of(mine, 'contact_frames', True)} / {median_of(mine, 'contact_frames', False)} | "
            f"{median_of(mine, 'contact_speed', True)} / {median_of(mine, 'contact_speed', False)} |"
        )


def main(argv: list[str] | None = None) -> None:
    args = sweep_arguments(__doc__, 200, argv)
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    sweep(args.world, args.tasks, seeds, args.jobs, args.out, episode=scripted_redraw)
    summarise(args.out)


if __name__ == "__main__":
    if sys.argv[1:2] == ["--summarise"]:
        summarise(*map(Path, sys.argv[2:]))
    else:
        main()

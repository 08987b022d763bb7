"""plato-diagnose: measure what a trained play policy does in its world, instead of guessing.

For a checkpoint (and optionally its training dataset) it reports, per task of its world (every
world: distances in px in Block2D, in mm in the Panda worlds, where "the robot" is the end-effector):

* success with the prior's z (what ``lerobot-eval`` measures) and, for PLATO / Play-LMP, with
  the posterior's z of the goal demonstration: a large gap means a weak prior, two low numbers a
  policy that cannot act even on a good plan;
* the first waypoint's distance to the goal demo's first waypoint, and to the robot: a copycat
  policy predicts its own position at a start at rest, where the demo's first target (object +
  offset) is far away;
* the mean robot speed of the rollouts next to the goal demos': a policy that barely moves shows
  here first;

and, from the dataset, the normalised L1 of the "copy" baseline (the previous action held), the
floor a learned policy's training L1 must beat by a wide margin to have learned anything but
copying, and the fit by kind of frame: the policy's first action from a fresh state (as at an
evaluation start or a re-plan) on training frames that start a stage at rest, wait at rest,
touch the object, or move freely, with the goal of the frame's interaction, next to the error
of "stay where you are". The world is the checkpoint's (``--world`` where two worlds share a
layout, as Block3D-Flat and Block3D-Platforms do). Usage::

    plato-diagnose --checkpoint outputs/plato/checkpoints/last/pretrained_model \\
        --dataset data/block2d_play_segmented --episodes 10 --output outputs/plato_diagnose.json
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
import pyarrow.parquet as pq
import torch
from tqdm import tqdm

from plato_lerobot import features as F
from plato_lerobot.lifetime import follow_parent_from_env
from plato_lerobot.policies.common.batching import action_changepoints, clip_inputs
from plato_lerobot.worlds.registry import WORLDS, WorldSpec


@dataclass(frozen=True)
class RobotAxes:
    """Where a world keeps the robot's position and velocity (in ``observation.state``) and the
    waypoint's position (in ``action``), read from its registry names, and how distances are reported."""

    world: str
    gym_id: str
    position: list[int]
    velocity: list[int]
    target: list[int]
    unit: str  # of the reported distances: px (Block2D) or mm (the Panda worlds, which work in m)
    scale: float  # world length -> unit
    rest_speed: float  # a robot slower than this (world length per second) is at rest

    @classmethod
    def of(cls, spec: WorldSpec) -> RobotAxes:
        names, metres = spec.agent_pos_names, spec.length_unit == "m"
        prefix = "ee_" if metres else ""
        axes = [axis for axis in "xyz" if prefix + axis in names]
        return cls(
            spec.name,
            spec.gym_id,
            [names.index(prefix + a) for a in axes],
            [names.index(f"{prefix}v{a}") for a in axes],
            [spec.action_names.index(f"target_{a}") for a in axes],
            unit="mm" if metres else "px",
            scale=1000.0 if metres else 1.0,
            # Block2D's kinematic ego reads exactly 0 when stopped; the OSC holding a pose < 1e-4 m/s.
            rest_speed=0.005 if metres else 1.0,
        )

    def distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return np.linalg.norm(a - b, axis=-1) * self.scale

    def speed(self, state: np.ndarray) -> np.ndarray:
        return np.linalg.norm(state[..., self.velocity], axis=-1) * self.scale


def load_policy(checkpoint: str):
    """Policy and LeRobot processors of a checkpoint (type read from its config.json)."""
    from lerobot.configs.policies import PreTrainedConfig
    from lerobot.policies.factory import get_policy_class, make_pre_post_processors

    from plato_lerobot.policies.common.checkpoint_check import require_safe_checkpoint

    checkpoint = str(require_safe_checkpoint(checkpoint))  # before LeRobot instantiates what it names
    config = PreTrainedConfig.from_pretrained(checkpoint)
    policy = get_policy_class(config.type).from_pretrained(checkpoint)
    policy.config.device = "cpu"
    policy.to("cpu").eval()
    preprocess, postprocess = make_pre_post_processors(
        policy.config, pretrained_path=checkpoint, preprocessor_overrides={"device_processor": {"device": "cpu"}}
    )
    return policy, preprocess, postprocess


def to_policy(obs: dict) -> dict:
    return {key: torch.as_tensor(obs[env_key], dtype=torch.float32) for env_key, key in F.ENV_TO_DATASET_KEY.items()}


def copy_baseline_l1(root: Path) -> float:
    """Mean |a_t - a_{t-1}| / std over the frames of a dataset (inside episodes): the copy floor."""
    stats = json.loads((root / "meta" / "stats.json").read_text())[F.ACTION]
    std = np.maximum(np.asarray(stats["std"], dtype=np.float64), 1e-8)
    errors = []
    for path in sorted(root.glob("data/*/*.parquet")):
        table = pq.read_table(path, columns=[F.ACTION, "episode_index"])
        action = np.stack(table.column(F.ACTION).to_numpy(zero_copy_only=False)).astype(np.float64)
        episode = table.column("episode_index").to_numpy()
        same = episode[1:] == episode[:-1]
        errors.append((np.abs(np.diff(action, axis=0)) / std)[same])
    return float(np.concatenate(errors).mean())


FRAME_KINDS = ("start at rest", "wait at rest", "in contact", "moving")


def frame_kinds(
    axes: RobotAxes, state: np.ndarray, action: np.ndarray, contact: np.ndarray, offsets: np.ndarray
) -> np.ndarray:
    """Kind of every frame: 0 a stage starts at rest, 1 waits at rest, 2 in contact, 3 moving.

    "At rest" is a robot slower than ``axes.rest_speed``; a stage starts at a changepoint, the
    frames the training loss weights (``changepoint_weight``).
    """
    changed = action_changepoints(action, offsets)
    rest = axes.speed(state) < axes.rest_speed * axes.scale
    return np.select([rest & changed, rest & ~contact, contact], [0, 1, 2], default=3)


def fit_by_frame_kind(
    axes: RobotAxes, policy, preprocess, postprocess, root: Path, per_kind: int = 200, seed: int = 0
) -> dict:
    """First-step waypoint error (``axes.unit``) per frame kind; the goal is the segmented dataset's
    ``observation.goal`` (the object state after the frame's interaction), as in evaluation."""
    columns = [F.OBS_STATE, F.OBS_ENV_STATE, F.OBS_GOAL, F.ACTION, F.CONTACT_SMOOTHED, "episode_index"]
    tables = [pq.read_table(path, columns=columns) for path in sorted(root.glob("data/*/*.parquet"))]
    data = {
        key: np.concatenate([np.stack(t.column(key).to_numpy(zero_copy_only=False)) for t in tables]) for key in columns
    }
    episode = data["episode_index"].reshape(-1)
    offsets = np.r_[np.flatnonzero(np.r_[True, episode[1:] != episode[:-1]]), len(episode)]
    contact = data[F.CONTACT_SMOOTHED].reshape(-1).astype(bool)
    kinds = frame_kinds(axes, data[F.OBS_STATE], data[F.ACTION], contact, offsets)
    rng, result = np.random.default_rng(seed), {}
    for kind, name in enumerate(FRAME_KINDS):
        frames = np.flatnonzero(kinds == kind)
        if not len(frames):
            continue
        frames = rng.choice(frames, size=min(per_kind, len(frames)), replace=False)
        observation = {
            F.OBS_STATE: torch.from_numpy(data[F.OBS_STATE][frames]).float(),
            F.OBS_ENV_STATE: torch.from_numpy(data[F.OBS_ENV_STATE][frames]).float(),
            F.OBS_GOAL: torch.from_numpy(data[F.OBS_GOAL][frames]).float(),
        }
        policy.reset()
        with torch.no_grad():
            predicted = postprocess(policy.select_action(preprocess(observation))).numpy()
        label, robot = data[F.ACTION][frames][:, axes.target], data[F.OBS_STATE][frames][:, axes.position]
        predicted = predicted[:, axes.target]
        result[name] = {
            "frames": int((kinds == kind).sum()),
            "policy_error": float(axes.distance(predicted, label).mean()),
            "stay_error": float(axes.distance(robot, label).mean()),
            "policy_from_robot": float(axes.distance(predicted, robot).mean()),
        }
    return result


def demo_states(axes: RobotAxes, task: str, seed: int) -> tuple[list[dict], np.ndarray, np.ndarray]:
    """Observations along the goal demo (start included), the demo's waypoints and its contact bits."""
    env = gym.make(axes.gym_id, task=task, render_mode=None)
    obs, _ = env.reset(seed=seed)
    demo = env.unwrapped.goal_demo
    observations, contacts = [obs], []
    for action in demo:
        obs, _, _, _, info = env.step(action)
        observations.append(obs)
        contacts.append(info[F.INFO_CONTACT])
    env.close()
    return observations, demo, np.array(contacts, bool)


def posterior_plan(policy, preprocess, observations: list[dict], contacts: np.ndarray) -> torch.Tensor:
    """The posterior's mean z of the demo: PLATO encodes the window around its first contact."""
    horizon = policy.config.horizon
    first = 0
    if getattr(policy.config, "soft_boundary", None) is not None and contacts.any():
        first = max(int(np.argmax(contacts)) - policy.config.soft_boundary, 0)
    frames = [observations[min(first + i, len(observations) - 1)] for i in range(horizon)]
    batches = [preprocess(to_policy(obs)) for obs in frames]
    states = torch.stack([torch.cat([b[F.OBS_STATE][0], b[F.OBS_ENV_STATE][0]]) for b in batches])[None]
    states = clip_inputs(states, policy.config.input_clip)  # as the policy's own inputs
    with torch.no_grad():
        return policy.posterior(states).mean


def rollout(
    axes: RobotAxes, policy, preprocess, postprocess, task: str, seed: int, plan: torch.Tensor | None = None
) -> dict:
    """One evaluation episode (a fresh env, as lerobot-eval's): success, robot speed, the first waypoint."""
    env = gym.make(axes.gym_id, task=task, render_mode=None)
    obs, _ = env.reset(seed=seed)
    demo = env.unwrapped.goal_demo
    policy.reset()
    if plan is not None:
        policy.fix_plan(plan)
    success, speeds, first = False, [], None
    while True:
        with torch.no_grad():
            action = postprocess(policy.select_action(preprocess(to_policy(obs))))[0].numpy()
        if first is None:
            robot, target, demo_target = obs[F.ENV_AGENT_POS][axes.position], action[axes.target], demo[0, axes.target]
            first = {
                "first_waypoint_error": float(axes.distance(target, demo_target)),
                "first_waypoint_from_robot": float(axes.distance(target, robot)),
                "demo_first_waypoint_from_robot": float(axes.distance(demo_target, robot)),
            }
        obs, _, terminated, truncated, info = env.step(action)
        speeds.append(float(axes.speed(obs[F.ENV_AGENT_POS])))
        success = success or bool(info[F.INFO_IS_SUCCESS])
        if terminated or truncated:
            env.close()
            return {"success": success, "speed": float(np.mean(speeds)), **first}


def demo_speed(axes: RobotAxes, observations: list[dict]) -> float:
    return float(np.mean([axes.speed(obs[F.ENV_AGENT_POS]) for obs in observations[1:]]))


def diagnose(axes: RobotAxes, checkpoint: str, loaded, tasks: list[str], episodes: int, seed: int = 200_000) -> dict:
    """Rollouts of ``loaded`` = (policy, preprocess, postprocess) on every task of ``axes.world``, summarised."""
    policy, preprocess, postprocess = loaded
    latent = bool(getattr(policy, "latent_dim", 0))
    results = {}
    for task in tqdm(tasks, desc="diagnose", unit="task"):
        rows = []
        for episode in range(episodes):
            episode_seed = seed + episode
            observations, _, contacts = demo_states(axes, task, episode_seed)
            row = {
                "prior": rollout(axes, policy, preprocess, postprocess, task, episode_seed),
                "demo_speed": demo_speed(axes, observations),
            }
            if latent:
                plan = posterior_plan(policy, preprocess, observations, contacts)
                row["posterior"] = rollout(axes, policy, preprocess, postprocess, task, episode_seed, plan)
            rows.append(row)
        results[task] = summarise(rows)
    return {
        "checkpoint": checkpoint,
        "policy": policy.config.type,
        "world": axes.world,
        "distance_unit": axes.unit,
        "episodes_per_task": episodes,
        "tasks": results,
    }


def summarise(rows: list[dict]) -> dict:
    summary = {"demo_speed": float(np.mean([r["demo_speed"] for r in rows]))}
    for source in ("prior", "posterior"):
        if source in rows[0]:
            summary[source] = {key: float(np.mean([r[source][key] for r in rows])) for key in rows[0][source]}
    return summary


def print_report(report: dict) -> None:
    tasks, unit = report["tasks"], report["distance_unit"]
    latent = "posterior" in next(iter(tasks.values()))
    header = "task            success(prior)" + ("  success(posterior)" if latent else "")
    print(
        f"\n{report['policy']} at {report['checkpoint']} in {report['world']} "
        f"({report['episodes_per_task']} episodes per task)"
    )
    print(
        header + f"  1st waypoint: err / from robot / demo's from robot ({unit})  robot speed / demo speed ({unit}/s)"
    )
    for task, row in tasks.items():
        line = f"{task:<15} {row['prior']['success']:>13.0%}"
        if latent:
            line += f"  {row['posterior']['success']:>18.0%}"
        p = row["prior"]
        waypoint = (
            f"{p['first_waypoint_error']:.1f} / {p['first_waypoint_from_robot']:.1f} / "
            f"{p['demo_first_waypoint_from_robot']:.1f}"
        )
        line += f"  {waypoint:>52}  {p['speed']:>15.1f} / {row['demo_speed']:.1f}"
        print(line)
    mean = {
        source: np.mean([row[source]["success"] for row in tasks.values()])
        for source in ("prior", "posterior")
        if source in next(iter(tasks.values()))
    }
    print("average success: " + ", ".join(f"{source} z {value:.1%}" for source, value in mean.items()))
    if "copy_baseline_l1" in report:
        print(f"copy baseline (previous action held) L1 on the dataset, normalised: {report['copy_baseline_l1']:.3f}")
    if "fit_by_frame_kind" in report:
        print(
            f"first-step waypoint on training frames ({unit}): error of the policy / of 'stay where you are'; "
            "policy's distance from the robot"
        )
        for name, row in report["fit_by_frame_kind"].items():
            print(
                f"  {name:<14} {row['policy_error']:>6.1f} / {row['stay_error']:>5.1f}; "
                f"{row['policy_from_robot']:>5.1f}  ({row['frames']} frames)"
            )


def checkpoint_world(checkpoint: str, asked: str | None) -> tuple[str | None, str | None]:
    """The world to diagnose in, or None and the problem: the checkpoint's, or ``asked`` where its
    layout is several worlds' (Block3D-Flat and Block3D-Platforms share one)."""
    from plato_lerobot.policies.common.checkpoint_check import inspect_checkpoint

    checked = inspect_checkpoint(checkpoint, world=asked)  # read as data: nothing of it runs yet
    if not checked.ok:
        return None, "; ".join(checked.problems)
    if asked is not None:
        return asked, None
    worlds = checked.worlds
    if len(worlds) == 1:
        return worlds[0], None
    if not worlds:
        return None, "trained on a layout no PLATO world has"
    return None, f"trained on play that {' and '.join(worlds)} share: pass --world {' or --world '.join(worlds)}"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="plato-diagnose", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--checkpoint", required=True, help="a pretrained_model folder")
    parser.add_argument("--world", choices=sorted(WORLDS), help="the world to roll out in (default: the checkpoint's)")
    parser.add_argument("--dataset", type=Path, help="the training dataset's root, for the copy baseline")
    parser.add_argument("--tasks", default="all", help="comma-separated tasks of the world, or all")
    parser.add_argument("--episodes", type=int, default=10, help="episodes per task")
    parser.add_argument("--output", type=Path, help="write the report as JSON here")
    args = parser.parse_args(argv)
    follow_parent_from_env()  # started by plato-benchmark: stop when it dies
    if args.episodes < 1:
        parser.error("--episodes must be >= 1")
    if not (Path(args.checkpoint) / "config.json").exists():
        parser.error(
            f"{args.checkpoint} has no config.json: pass a checkpoint's pretrained_model folder, "
            "e.g. outputs/plato/checkpoints/last/pretrained_model"
        )
    if args.dataset is not None and not (args.dataset / "meta" / "stats.json").exists():
        parser.error(
            f"{args.dataset} is not a LeRobotDataset with statistics (no meta/stats.json): pass the "
            "segmented play the checkpoint was trained on (plato-segment's --output)"
        )
    world, problem = checkpoint_world(args.checkpoint, args.world)
    if world is None:
        parser.error(f"{args.checkpoint}: {problem}")
    spec = WORLDS[world]
    known = list(spec.tasks())
    tasks = known if args.tasks == "all" else args.tasks.split(",")
    if unknown := [task for task in tasks if task not in known]:
        parser.error(f"unknown {spec.title} tasks {unknown}; choose from {known}")
    if args.dataset is not None:
        from plato_lerobot.policies.common.world_layout import dataset_has_layout, known_layouts

        names = json.loads((args.dataset / "meta" / "info.json").read_text())["features"]
        if F.OBS_GOAL not in names or F.CONTACT_SMOOTHED not in names:
            parser.error(
                f"{args.dataset} is not segmented: run `plato-segment --input {args.dataset} --output <new root>`"
            )
        layout = next(layout for layout in known_layouts() if layout.world == world)
        if not dataset_has_layout(names, layout):
            parser.error(
                f"{args.dataset} is not {spec.title} play (its {F.OBS_STATE} / {F.OBS_ENV_STATE} are not "
                f"{spec.title}'s): pass the {spec.title} play the checkpoint was trained on"
            )
    torch.set_num_threads(1)
    axes = RobotAxes.of(spec)
    loaded = load_policy(args.checkpoint)
    report = diagnose(axes, args.checkpoint, loaded, tasks, args.episodes)
    if args.dataset is not None:
        report["copy_baseline_l1"] = copy_baseline_l1(args.dataset)
        report["fit_by_frame_kind"] = fit_by_frame_kind(axes, *loaded, args.dataset)
    print_report(report)
    if args.output:
        args.output.parent.mkdir(parents=True, exist_ok=True)
        args.output.write_text(json.dumps(report, indent=2))
        print(f"report: {args.output}")


if __name__ == "__main__":
    main()

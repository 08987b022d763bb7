"""The measurements behind ``plato-diagnose`` (``scripts/plato_diagnose.py``, which says what each one means): a checkpoint's rollouts with the prior's and the posterior's z, robot speed against the goal demos', the copy baseline and the fit by kind of frame."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from tqdm import tqdm

from plato_lerobot import features as F
from plato_lerobot.datasets.frames import read_columns
from plato_lerobot.policies.common.batching import action_changepoints, clip_inputs
from plato_lerobot.worlds.registry import WorldSpec


@dataclass(frozen=True)
class RobotAxes:
    """Where a world keeps the robot's position and velocity (in ``observation.state``), the
    waypoint's position (in ``action``) and the object's position (in ``observation.environment_state``
    and the goal), read from its registry names, and how distances are reported."""

    world: str
    gym_id: str
    position: list[int]
    velocity: list[int]
    target: list[int]
    object_position: list[int]
    unit: str  # of the reported distances: px (Block2D) or mm (the Panda worlds, which work in m)
    scale: float  # world length -> unit
    rest_speed: float  # a robot slower than this (world length per second) is at rest
    min_travel: float  # a goal closer than this (world length) to the object's start asks no motion of it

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
            # the (first) object's position leads its state in every world, the goal has the same layout
            [spec.environment_state_names.index(a) for a in axes],
            unit="mm" if metres else "px",
            scale=1000.0 if metres else 1.0,
            # Block2D's kinematic ego reads exactly 0 when stopped; the OSC holding a pose < 1e-4 m/s.
            rest_speed=0.005 if metres else 1.0,
            # a goal this close to the start asks no motion of the centre (rotations, drawer and door tasks)
            min_travel=0.01 if metres else 5.0,
        )

    def distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return np.linalg.norm(a - b, axis=-1) * self.scale

    def speed(self, state: np.ndarray) -> np.ndarray:
        return np.linalg.norm(state[..., self.velocity], axis=-1) * self.scale


CONTACT_FRAMES = 5  # the robot's speed at contact: the mean over this many first contact frames


def contact_speed(speeds: list[float], contacts: list[bool]) -> float | None:
    """The robot's mean speed over its first ``CONTACT_FRAMES`` frames in contact; None without contact.

    How fast the robot meets the object decides some tasks (a slow push slides a tall block that a
    fast one tips), and the mean speed over a whole episode hides it."""
    touching = [speed for speed, contact in zip(speeds, contacts, strict=True) if contact][:CONTACT_FRAMES]
    return float(np.mean(touching)) if touching else None


APPROACH_FRAMES = 5  # the robot's approach: its lowest speed over this many frames before the first contact


def approach_speed(speeds: list[float], contacts: list[bool]) -> float | None:
    """The robot's lowest speed over the ``APPROACH_FRAMES`` frames before its first contact; None without one.

    The scripted reach stops next to the object (a few px/s) and the push then strikes it; a policy that
    blends the reach into the push glides in at its cruising speed instead, and meets a tall Block2D
    block too slowly to tip it (docs/notes.md, "Block2D Tip, measured"). Near 0 here means the robot
    braked before it struck; its cruising speed means it glided."""
    if True not in contacts or contacts.index(True) == 0:
        return None
    first = contacts.index(True)
    return float(min(speeds[max(0, first - APPROACH_FRAMES) : first]))


def object_travel(axes: RobotAxes, positions: np.ndarray, goal: np.ndarray) -> dict:
    """How the object's centre moved against the goal: its closest approach, and how far it went past.

    ``positions`` (T + 1, d) runs from the start. "Past the goal" is the furthest progress along the
    start -> goal line beyond the goal itself (negative: it never got there), None for a goal that asks
    no motion of the centre. A lift that overshoots its goal height and a lift that never leaves the
    surface both fail the same success test; these two numbers tell them apart."""
    start, wanted = positions[0], goal - positions[0]
    closest = float(axes.distance(positions, goal).min())
    length = float(np.linalg.norm(wanted))
    if length < axes.min_travel:
        return {"object_closest": closest, "object_past_goal": None}
    progress = (positions - start) @ (wanted / length)
    return {"object_closest": closest, "object_past_goal": float(progress.max() - length) * axes.scale}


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
    columns, offsets = read_columns(root, [F.ACTION])
    action = columns[F.ACTION].astype(np.float64)
    same = np.ones(len(action) - 1, dtype=bool)
    same[offsets[1:-1] - 1] = False  # no difference across an episode boundary
    return float((np.abs(np.diff(action, axis=0)) / std)[same].mean())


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
    data, offsets = read_columns(root, [F.OBS_STATE, F.OBS_ENV_STATE, F.OBS_GOAL, F.ACTION, F.CONTACT_SMOOTHED])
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
    success, speeds, contacts, first = False, [], [], None
    objects = [obs[F.ENV_ENVIRONMENT_STATE][axes.object_position]]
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
        contacts.append(bool(info[F.INFO_CONTACT]))
        objects.append(obs[F.ENV_ENVIRONMENT_STATE][axes.object_position])
        success = success or bool(info[F.INFO_IS_SUCCESS])
        if terminated or truncated:
            env.close()
            return {
                "success": success,
                "speed": float(np.mean(speeds)),
                "contact_speed": contact_speed(speeds, contacts),
                "approach_speed": approach_speed(speeds, contacts),
                **first,
                **object_travel(axes, np.array(objects), obs[F.ENV_GOAL][axes.object_position]),
            }


def demo_speeds(axes: RobotAxes, observations: list[dict], contacts: np.ndarray) -> dict:
    """The goal demo's mean robot speed and its speed at contact, as ``rollout`` measures the policy's."""
    speeds, contacts = [float(axes.speed(obs[F.ENV_AGENT_POS])) for obs in observations[1:]], list(contacts)
    return {
        "demo_speed": float(np.mean(speeds)),
        "demo_contact_speed": contact_speed(speeds, contacts),
        "demo_approach_speed": approach_speed(speeds, contacts),
    }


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
                **demo_speeds(axes, observations, contacts),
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


def mean_of_measured(values: list[float | None]) -> float | None:
    """The mean over the episodes that have the value (a speed at contact needs a contact); None if none has."""
    measured = [value for value in values if value is not None]
    return float(np.mean(measured)) if measured else None


def summarise(rows: list[dict]) -> dict:
    """Means over a task's episodes; the object's travel also over its failed episodes alone (``failed_*``,
    None when none failed), since where the object went matters where it did not reach the goal."""
    demo_keys = ("demo_speed", "demo_contact_speed", "demo_approach_speed")
    summary = {key: mean_of_measured([r[key] for r in rows]) for key in demo_keys}
    for source in ("prior", "posterior"):
        if source in rows[0]:
            summary[source] = {key: mean_of_measured([r[source][key] for r in rows]) for key in rows[0][source]}
            failed = [r[source] for r in rows if not r[source]["success"]]
            for key in ("object_closest", "object_past_goal"):
                if key in rows[0][source]:
                    summary[source][f"failed_{key}"] = mean_of_measured([r[key] for r in failed])
    return summary


def speed_text(speed: float | None) -> str:
    return "no contact" if speed is None else f"{speed:.1f}"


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
        f"  at contact / demo's  slowest before contact / demo's  failures' object: closest to goal / past it ({unit})"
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
        line += f"  {speed_text(p['contact_speed']):>10} / {speed_text(row['demo_contact_speed'])}"
        line += f"  {speed_text(p['approach_speed']):>21} / {speed_text(row['demo_approach_speed'])}"
        closest, past = p["failed_object_closest"], p["failed_object_past_goal"]
        line += f"  {'-' if closest is None else f'{closest:.1f}':>27} / {'-' if past is None else f'{past:+.1f}'}"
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

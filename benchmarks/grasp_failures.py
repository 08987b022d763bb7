"""How a checkpoint fails the 3D grasping tasks (rotations, lifts): no grasp, a crooked grasp, the wrong way, too little.

    python benchmarks/grasp_failures.py pretrained/block3d_flat/plato --world block3d_flat --episodes 10 --out F.json
    python benchmarks/grasp_failures.py CKPT --world block3d_platforms --episodes 10 --out F.json    # the lifts

For each grasping task of the world (``rotate_*``, ``lift_*``) and evaluation seed (100000 onwards,
as ``lerobot-eval`` in the benchmark's seed 0), one rollout with the prior's z, as ``lerobot-eval``
runs it, and the task's goal demo replayed from the same start (what the scripted grasp does). Per
episode: success; whether both finger pads ever touched the object; whether the gripper was ever
commanded closed with the end-effector at the object (the grasp; a push approaches with the
gripper nearly closed, so a close command alone says nothing); the gripper's yaw against the
nearest of the box's two grasp axes at that grasp (0: square to a face; 45
degrees: halfway between the two, where a decoder that blends the play's two grasp yaws lands;
boxes only); how far the end-effector strays sideways while the fingers close (the scripted grasp
holds still until both pads touch); and the gripper's yaw change while commanded closed.
Rotations add the object's yaw change against the goal's (wrapped to +-180 degrees); lifts how
high the object rose and how far from the goal it ended. ``plato-diagnose``'s success rates do
not tell these faults apart.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from tqdm import tqdm

import plato_lerobot  # noqa: F401  registers the worlds and policies
from plato_lerobot import features as F
from plato_lerobot.benchmark.diagnostics import load_policy, to_policy
from plato_lerobot.benchmark.latents import primitive_labels
from plato_lerobot.datasets.frames import read_columns
from plato_lerobot.policies.common.checkpoint_check import inspect_checkpoint
from plato_lerobot.scripts.arguments import positive
from plato_lerobot.worlds.registry import WORLDS

CLOSED = 128  # gripper command above which the hand is closing (0 open .. 255 closed)
LIFTED = 0.02  # m: the object rose this far above its start: it was lifted
CLOSING_STEPS = 10  # steps after the grasp's first close command over which the sideways drift is measured
# A close command counts as the grasp's only with the end-effector at the object: within this of its centre
# sideways and at most GRASP_ABOVE_TOP above its top (a push approaches with the gripper nearly closed too).
GRASP_REACH = 0.03  # m
GRASP_ABOVE_TOP = 0.02  # m
GRASP_KINDS = ("rotate", "lift")
BOX_WORLDS = ("block3d_flat", "block3d_platforms")  # a mug is grasped by its handle: no grasp axis to measure


def layout(world: str) -> dict:
    """Where the object's position and yaw, the gripper's yaw, the finger contacts and the gripper command are."""
    spec = WORLDS[world]
    robot, objects = spec.agent_pos_names, spec.environment_state_names
    return {
        "position": [objects.index(axis) for axis in ("x", "y", "z")],
        "height": objects.index("size_z"),
        "ee_position": [robot.index(axis) for axis in ("ee_x", "ee_y", "ee_z")],
        "yaw": objects.index("yaw"),
        "ee_yaw": robot.index("ee_yaw"),
        "fingers": [robot.index("finger_left_contact"), robot.index("finger_right_contact")],
        "gripper": spec.action_names.index("target_gripper"),
    }


def wrapped_degrees(angle: float) -> float:
    return float(np.degrees((angle + np.pi) % (2 * np.pi) - np.pi))


def grasp_axis_error_degrees(ee_yaw: float, object_yaw: float) -> float:
    """The gripper's yaw off the nearest grasp axis of an upright box, in [-45, 45) degrees.

    The hand is symmetric and the box has two horizontal axes 90 degrees apart, so every 90 degrees
    of gripper yaw meets a face square."""
    return float((np.degrees(ee_yaw - object_yaw) + 45.0) % 90.0 - 45.0)


def at_object(robot: np.ndarray, objects: np.ndarray, at: dict) -> bool:
    """Whether the end-effector is where a top grasp closes: over the object's centre, not above its top."""
    ee, centre = robot[at["ee_position"]], objects[at["position"]]
    top = centre[2] + objects[at["height"]] / 2  # an upright box (a mug: its scale, the same rule)
    return bool(np.linalg.norm(ee[:2] - centre[:2]) < GRASP_REACH and ee[2] < top + GRASP_ABOVE_TOP)


def trace(env, obs: dict, act, world: str) -> dict:
    """Run one episode from the reset that gave ``obs``, ``act(obs)`` giving each action (None ends it early)."""
    at = layout(world)
    start = obs[F.ENV_ENVIRONMENT_STATE].copy()
    success, both_fingers, turned_closed, steps, axis_error, rise = False, False, 0.0, 0, None, 0.0
    close_step, both_pads_step = None, None
    ee_xy = [obs[F.ENV_AGENT_POS][at["ee_position"][:2]].copy()]  # ee_xy[k]: before step k
    while (action := act(obs)) is not None:
        before = obs[F.ENV_AGENT_POS][at["ee_yaw"]]
        closing = action[at["gripper"]] > CLOSED
        if closing and close_step is None and at_object(obs[F.ENV_AGENT_POS], obs[F.ENV_ENVIRONMENT_STATE], at):
            close_step = steps
            if world in BOX_WORLDS:
                axis_error = grasp_axis_error_degrees(before, obs[F.ENV_ENVIRONMENT_STATE][at["yaw"]])
        obs, _, terminated, truncated, info = env.step(action)
        robot = obs[F.ENV_AGENT_POS]
        ee_xy.append(robot[at["ee_position"][:2]].copy())
        if closing:
            turned_closed += wrapped_degrees(robot[at["ee_yaw"]] - before)
        if np.all(robot[at["fingers"]] > 0.5):
            both_fingers = True
            if close_step is not None and both_pads_step is None:
                both_pads_step = steps
        rise = max(rise, float(obs[F.ENV_ENVIRONMENT_STATE][at["position"][2]] - start[at["position"][2]]))
        success |= bool(info[F.INFO_IS_SUCCESS])
        steps += 1
        if terminated or truncated:
            break
    return {
        "success": success,
        "both_fingers_touched": both_fingers,
        "closed_at_object": close_step is not None,
        "grasp_axis_error_deg": None if axis_error is None else round(axis_error, 1),
        "drift_while_closing_mm": closing_drift_mm(ee_xy, close_step, both_pads_step),
        "gripper_turn_while_closed_deg": round(turned_closed, 1),
        "steps": steps,
        "max_rise": rise,
        "final": obs[F.ENV_ENVIRONMENT_STATE].copy(),
    }


def closing_drift_mm(ee_xy: list[np.ndarray], close_step: int | None, both_pads_step: int | None) -> float | None:
    """How far the end-effector strays sideways while the fingers close: from where it was first
    commanded closed, over the next ``CLOSING_STEPS`` steps or until both pads touch. The fingers
    take about 8 steps to reach a box (15 of 255 units a step); the scripted grasp holds still."""
    if close_step is None:
        return None
    last = close_step + CLOSING_STEPS if both_pads_step is None else min(close_step + CLOSING_STEPS, both_pads_step)
    window = ee_xy[close_step + 1 : last + 1]  # the positions after each step of the window
    return round(1000 * max((float(np.linalg.norm(xy - ee_xy[close_step])) for xy in window), default=0.0), 1)


def rollout(env, world: str, task: str, seed: int, policy, preprocess, postprocess) -> dict:
    """The policy's episode (prior z, as lerobot-eval), and the goal demo replayed from the same start.

    ``env`` is the world in ``task`` mode; a reset with a seed rebuilds it, so one env serves every seed."""
    at = layout(world)
    obs, _ = env.reset(seed=seed)
    policy.reset()
    start, goal = obs[F.ENV_ENVIRONMENT_STATE].copy(), obs[F.ENV_GOAL].copy()

    def policy_action(obs):
        with torch.no_grad():
            return postprocess(policy.select_action(preprocess(to_policy(obs))))[0].numpy()

    mine = trace(env, obs, policy_action, world)
    obs, _ = env.reset(seed=seed)  # the same start and goal
    demo_actions = iter(env.unwrapped.goal_demo)
    demo = trace(env, obs, lambda obs: next(demo_actions, None), world)
    final = mine.pop("final")
    row = {"task": task, "seed": seed, **{k: v for k, v in mine.items() if k != "max_rise"}}
    row["demo_drift_while_closing_mm"] = demo["drift_while_closing_mm"]
    row["demo_grasp_axis_error_deg"] = demo["grasp_axis_error_deg"]
    if task.startswith("rotate"):
        goal_turn = wrapped_degrees(goal[at["yaw"]] - start[at["yaw"]])
        turn = wrapped_degrees(final[at["yaw"]] - start[at["yaw"]])
        row |= {
            "goal_turn_deg": round(goal_turn, 1),
            "object_turn_deg": round(turn, 1),
            "wrong_way": bool(np.sign(turn) != np.sign(goal_turn) and abs(turn) > 15),
        }
    else:
        row |= {
            "max_rise_mm": round(1000 * mine["max_rise"], 1),
            "final_error_mm": round(1000 * float(np.linalg.norm(final[at["position"]] - goal[at["position"]])), 1),
        }
    return row


FED_FROM = 15  # the play-fit's policy is reset this many frames before the close command and fed the play from there


def play_grasps(root: Path, world: str) -> tuple[dict, list[tuple[int, int]]]:
    """The segmented play's columns and its grasps: (close, release) frame pairs, ``close`` the first
    frame of a grasping primitive whose label closes the gripper at least ``FED_FROM`` frames into its
    episode, ``release`` the first frame after it whose label leaves that pose (the lift or turn).
    Between the two the scripted label holds still while the fingers close."""
    at, spec = layout(world), WORLDS[world]
    pose = [spec.action_names.index(f"target_{axis}") for axis in ("x", "y", "z", "yaw")]
    data, offsets = read_columns(root, [F.OBS_STATE, F.OBS_ENV_STATE, F.OBS_GOAL, F.ACTION])
    primitive, action = primitive_labels(root), data[F.ACTION]
    episode = np.searchsorted(offsets, np.arange(len(action)), side="right")
    closes = np.flatnonzero(
        (action[1:, at["gripper"]] > CLOSED) & (action[:-1, at["gripper"]] <= CLOSED) & (episode[1:] == episode[:-1])
    )
    grasps = []
    for close in closes + 1:
        if not primitive[close].startswith(GRASP_KINDS) or close - FED_FROM < offsets[episode[close] - 1]:
            continue
        end = offsets[episode[close]]
        moved = np.flatnonzero(np.abs(action[close:end, pose] - action[close, pose]).max(axis=1) > 1e-6)
        if len(moved):
            grasps.append((int(close), int(close + moved[0])))
    return data, grasps


def predicted_waypoints(
    data: dict, frames: np.ndarray, goals: np.ndarray, policy, preprocess, postprocess
) -> np.ndarray:
    """The policy's actions at ``frames`` (B, T) of the play, one batch row per sequence, fed the
    play's observations in order (reset before the first, lerobot-eval's re-plan cadence after),
    each row with the goal at ``goals`` (B,)."""
    policy.reset()
    goal = torch.from_numpy(data[F.OBS_GOAL][goals]).float()
    actions = []
    for step in range(frames.shape[1]):
        at = frames[:, step]
        observation = {
            F.OBS_STATE: torch.from_numpy(data[F.OBS_STATE][at]).float(),
            F.OBS_ENV_STATE: torch.from_numpy(data[F.OBS_ENV_STATE][at]).float(),
            F.OBS_GOAL: goal,
        }
        with torch.no_grad():
            actions.append(postprocess(policy.select_action(preprocess(observation))).numpy())
    return np.stack(actions, axis=1)


def closing_errors(data: dict, world: str, predicted: np.ndarray, frames: np.ndarray, release: np.ndarray) -> dict:
    """Median errors of ``predicted`` (N, action) at closing ``frames`` (N,) whose grasp releases at ``release``."""
    at, spec = layout(world), WORLDS[world]
    xyz = [spec.action_names.index(f"target_{axis}") for axis in ("x", "y", "z")]
    yaw = spec.action_names.index("target_yaw")
    label, after = data[F.ACTION][frames], data[F.ACTION][release]
    error = predicted[:, xyz] - label[:, xyz]
    way = after[:, xyz] - label[:, xyz]
    moves = np.linalg.norm(way, axis=1) > 0.01  # the next waypoint is more than 1 cm away
    toward = (error[moves] * way[moves]).sum(axis=1) / (way[moves] ** 2).sum(axis=1)
    sideways = 1000 * np.linalg.norm(error[:, :2], axis=1)
    robot = 1000 * np.linalg.norm(data[F.OBS_STATE][frames][:, at["ee_position"][:2]] - label[:, xyz[:2]], axis=1)
    return {
        "frames": len(frames),
        "sideways_error_mm_median": round(float(np.median(sideways)), 1),
        "sideways_error_mm_p90": round(float(np.percentile(sideways, 90)), 1),
        "yaw_error_deg_median": round(
            float(np.median([abs(wrapped_degrees(a)) for a in predicted[:, yaw] - label[:, yaw]])), 1
        ),
        "share_toward_next_waypoint_median": round(float(np.median(toward)), 2) if len(toward) else None,
        "commanded_closed_%": round(100 * float(np.mean(predicted[:, at["gripper"]] > CLOSED)), 1),
        "robot_sideways_from_label_mm_median": round(float(np.median(robot)), 1),
    }


def fit_on_play_grasps(root: Path, world: str, policy, preprocess, postprocess) -> dict:
    """How well the policy fits the play's own grasps while the fingers close, fed the play's observations.

    ``fed``: reset ``FED_FROM`` frames before the close command (as at an evaluation start there) and
    fed every frame since; ``fresh``: reset at each closing frame (what a re-plan does: the GRU state
    is zeroed). The scripted label holds the robot's pose there, so any sideways error is the drift
    the policy commands; ``share_toward_next_waypoint`` is how far along the way to the waypoint after
    the grasp it lies (0: holding, 1: already there)."""
    data, grasps = play_grasps(root, world)
    if not grasps:
        raise SystemExit(f"{root}: no grasp (a lift or rotation whose label closes the gripper) in this play.")
    close, release = (np.array(side) for side in zip(*grasps, strict=True))
    longest = int((release - close).max())
    frames = close[:, None] + np.arange(-FED_FROM, longest)[None]
    frames = np.minimum(frames, release[:, None] - 1)  # steps past a short grasp repeat its last frame: not scored
    fed = predicted_waypoints(data, frames, close, policy, preprocess, postprocess)
    closing = np.arange(-FED_FROM, longest)[None] >= 0
    scored = closing & (close[:, None] + np.arange(-FED_FROM, longest)[None] < release[:, None])
    rows, steps = np.nonzero(scored)
    result = {"grasps": len(grasps), "closing_frames_median": float(np.median(release - close))}
    result["fed"] = closing_errors(data, world, fed[rows, steps], frames[rows, steps], release[rows])
    each = np.concatenate([np.arange(c, r) for c, r in grasps])
    owner = np.concatenate([np.full(r - c, r) for c, r in grasps])
    goals = np.concatenate([np.full(r - c, c) for c, r in grasps])
    fresh = predicted_waypoints(data, each[:, None], goals, policy, preprocess, postprocess)[:, 0]
    result["fresh"] = closing_errors(data, world, fresh, each, owner)
    return result


def median_abs(values: list[float | None]) -> float | None:
    known = [abs(v) for v in values if v is not None]
    return round(float(np.median(known)), 1) if known else None


def summarise(rows: list[dict]) -> dict:
    summary = {}
    for task in sorted({row["task"] for row in rows}):
        mine = [row for row in rows if row["task"] == task]
        failed = [row for row in mine if not row["success"]]
        line = {
            "episodes": len(mine),
            "success_%": round(100 * float(np.mean([row["success"] for row in mine])), 1),
            "failures_without_both_pads": sum(not row["both_fingers_touched"] for row in failed),
            "failures_never_closed_at_object": sum(not row["closed_at_object"] for row in failed),
            "median_abs_grasp_axis_error_deg_successes": median_abs(
                [r["grasp_axis_error_deg"] for r in mine if r["success"]]
            ),
            "median_abs_grasp_axis_error_deg_failures": median_abs([r["grasp_axis_error_deg"] for r in failed]),
            "median_abs_grasp_axis_error_deg_demos": median_abs([r["demo_grasp_axis_error_deg"] for r in mine]),
            "median_drift_while_closing_mm_successes": median_abs(
                [r["drift_while_closing_mm"] for r in mine if r["success"]]
            ),
            "median_drift_while_closing_mm_failures": median_abs([r["drift_while_closing_mm"] for r in failed]),
            "median_drift_while_closing_mm_demos": median_abs([r["demo_drift_while_closing_mm"] for r in mine]),
        }
        if task.startswith("rotate"):
            line |= {
                "failures_wrong_way": sum(row["wrong_way"] for row in failed),
                "failures_too_little": sum(
                    not row["wrong_way"] and abs(row["object_turn_deg"]) < abs(row["goal_turn_deg"]) for row in failed
                ),
            }
        else:
            line |= {
                "failures_never_lifted": sum(row["max_rise_mm"] < 1000 * LIFTED for row in failed),
                "failures_lifted_but_missed": sum(row["max_rise_mm"] >= 1000 * LIFTED for row in failed),
            }
        summary[task] = line
    return summary


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("checkpoint", help="a pretrained_model folder")
    grasping = [name for name, spec in WORLDS.items() if any(t.startswith(GRASP_KINDS) for t in spec.tasks())]
    parser.add_argument("--world", default="block3d_flat", choices=grasping)
    parser.add_argument("--episodes", type=positive(int), default=10, help="episodes per grasping task")
    parser.add_argument("--tasks", nargs="+", help="default: every grasping task of the world")
    parser.add_argument("--out", type=Path, help="JSON with every episode and the summary")
    parser.add_argument(
        "--play",
        type=Path,
        help="a segmented play of the world (the training play or held-out play): also measure the policy's fit on "
        "its grasps while the fingers close, fed the play's own observations",
    )
    args = parser.parse_args()
    tasks = [task for task in WORLDS[args.world].tasks() if task.startswith(GRASP_KINDS)]
    if args.tasks:
        if unknown := sorted(set(args.tasks) - set(tasks)):
            parser.error(f"{unknown} are not grasping tasks of {args.world}; those are {tasks}")
        tasks = [task for task in tasks if task in args.tasks]
    checked = inspect_checkpoint(args.checkpoint, world=args.world)  # read as data, before anything of it runs
    if not checked.ok:
        parser.error(f"{args.checkpoint}: " + "; ".join(checked.problems))
    if args.play is not None and not (args.play / "meta" / "tasks.parquet").exists():
        parser.error(f"--play {args.play}: not a LeRobotDataset root (no meta/tasks.parquet)")
    torch.set_num_threads(1)
    policy, preprocess, postprocess = load_policy(args.checkpoint)
    play_fit = None
    if args.play is not None:
        play_fit = fit_on_play_grasps(args.play, args.world, policy, preprocess, postprocess)
        print(f"fit on the play's grasps while the fingers close: {play_fit}")
    rows, bar = [], tqdm(total=len(tasks) * args.episodes, desc="rollouts")
    for task in tasks:
        env = gym.make(WORLDS[args.world].gym_id, task=task, render_mode=None, disable_env_checker=True)
        for episode in range(args.episodes):
            rows.append(rollout(env, args.world, task, 100_000 + episode, policy, preprocess, postprocess))
            bar.update()
        env.close()
    bar.close()
    summary = summarise(rows)
    for task, line in summary.items():
        print(f"{task}: {line}")
    if args.out:
        report = {"checkpoint": args.checkpoint, "summary": summary, "episodes": rows}
        if play_fit is not None:
            report["play_fit"] = {"play": str(args.play), **play_fit}
        args.out.write_text(json.dumps(report, indent=1))
        print(f"-> {args.out}")


if __name__ == "__main__":
    main()

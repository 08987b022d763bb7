"""Contact from what a tracker and the robot itself report, for play recorded without a contact sensor.

PLATO segments play at contact. A real robot rarely has a contact sensor, but it has an object
tracker (object pose) and its own state (tool position, gripper opening, whether it holds on).
Each world turns those into a raw "contact" bit (``tracked_contact`` on its env class); these are
the shared pieces, pure numpy over whole recordings (flat arrays plus episode ``offsets``, as in
``datasets/segment.py``).

The rule, per tracked part of the scene (a box, a mug's cup and handle, a drawer's handle):

- **grasped**: the tool point lies within ``grasp_gap`` of the part and the fingers are no wider
  than the part measured along the finger axis (plus ``grasp_margin``): closed on it;
- **pushed**: the tool point lies within ``near`` of the part while the part moves faster than
  ``speed``. A free object that slides, falls or spins after the release moves with no robot near
  it, and a robot that hovers next to a still object touches nothing: both stay off;
- **held back** (where ``held_near`` is set): the tool is within ``held_near`` of the part, its
  commanded waypoint is more than ``held_error`` away, yet it moves slower than ``held_speed``:
  the hand presses on something that does not give (a drawer at its stop, a door's edge). Only
  furniture gets it: next to a free box the same signs mark the start of every move.

Tracker noise is smoothed first: each tracked position is averaged over ``window`` centred frames
within its episode (offline segmentation may look ahead). Orientation is used as tracked.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TrackingThresholds:
    """A world's thresholds for :func:`tracked_part_contact`, in its length unit (px or m)."""

    window: int  # frames of centred position smoothing (odd; 1 = none)
    near: float  # tool point to part surface, counted as touching
    speed: float  # part speed (length unit / s) that counts as being moved; 0 = any
    grasp_gap: float = 0.0  # tool point to part surface when the fingers close on it
    grasp_margin: float = 0.0  # finger opening beyond the part's width that still holds it
    span: int = 2  # frames either side of the central difference that measures speed
    held_near: float = 0.0  # 'held back' within this of the part (0: never)
    held_error: float = 0.0  # ... while the commanded waypoint is further than this from the tool
    held_speed: float = 0.0  # ... and the tool moves slower than this (length unit / s)


@dataclass(frozen=True)
class GripperTrack:
    """What a gripper robot knows of itself, per frame: the point between its finger pads (N, 3), the unit
    axis the fingers close along (N, 3), the distance between the pads (N,), its commanded waypoint (N, 3)
    and its velocity (N, 3)."""

    tool: np.ndarray
    finger_axis: np.ndarray
    opening: np.ndarray
    command: np.ndarray
    velocity: np.ndarray


@dataclass(frozen=True)
class TrackedPart:
    """One part as an oriented box per frame: centre (N, 3), rotation (N, 3, 3), half extents (N, 3).

    ``limits`` replaces the world's thresholds for this part (a handle is touched whenever the hand is at
    it, moving or not; a door is pushed from further off than a box).
    """

    centre: np.ndarray
    rotation: np.ndarray
    half: np.ndarray
    limits: TrackingThresholds | None = None


def smooth_within_episodes(values: np.ndarray, offsets: np.ndarray, window: int) -> np.ndarray:
    """Centred moving average of ``values`` (N, D) over ``window`` frames, clipped to each episode."""
    values = np.asarray(values, np.float64)
    if window <= 1:
        return values
    t, lo, hi = _episode_window(offsets, window // 2)
    csum = np.concatenate([np.zeros((1, values.shape[1])), np.cumsum(values, axis=0)])
    return (csum[hi + 1] - csum[lo]) / (hi - lo + 1)[:, None]


def speed_within_episodes(positions: np.ndarray, offsets: np.ndarray, span: int, fps: float) -> np.ndarray:
    """Speed (units / s) by the central difference over ``span`` frames either side, clipped to each episode."""
    _, lo, hi = _episode_window(offsets, span)
    steps = np.maximum(hi - lo, 1)
    return np.linalg.norm(positions[hi] - positions[lo], axis=1) * fps / steps


def _episode_window(offsets: np.ndarray, half: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every frame's index and the first and last frame of its ``half``-wide window inside its episode."""
    n = int(offsets[-1])
    t = np.arange(n)
    episode = np.repeat(np.arange(len(offsets) - 1), np.diff(offsets))
    lo = np.maximum(t - half, offsets[:-1][episode])
    hi = np.minimum(t + half, offsets[1:][episode] - 1)
    return t, lo, hi


def euler_matrices(euler: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations of pybullet roll-pitch-yaw angles (N, 3): ``Rz(yaw) Ry(pitch) Rx(roll)``."""
    euler = np.asarray(euler, np.float64)
    cr, sr = np.cos(euler[:, 0]), np.sin(euler[:, 0])
    cp, sp = np.cos(euler[:, 1]), np.sin(euler[:, 1])
    cy, sy = np.cos(euler[:, 2]), np.sin(euler[:, 2])
    return np.stack([
        np.stack([cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr], -1),
        np.stack([sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr], -1),
        np.stack([-sp, cp * sr, cp * cr], -1),
    ], -2)  # fmt: skip


def yaw_matrices(yaw: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations about z."""
    yaw = np.asarray(yaw, np.float64)
    return euler_matrices(np.stack([np.zeros_like(yaw), np.zeros_like(yaw), yaw], -1))


def box_gap(point: np.ndarray, part: TrackedPart) -> np.ndarray:
    """Signed distance from ``point`` (N, 3) to the part's surface: negative inside."""
    local = np.einsum("nji,nj->ni", part.rotation, point - part.centre)
    excess = np.abs(local) - part.half
    return np.linalg.norm(np.maximum(excess, 0.0), axis=1) + np.minimum(excess.max(axis=1), 0.0)


def width_along(part: TrackedPart, direction: np.ndarray) -> np.ndarray:
    """The part's full width along the unit ``direction`` (N, 3)."""
    local = np.einsum("nji,nj->ni", part.rotation, direction)
    return 2.0 * (np.abs(local) * part.half).sum(axis=1)


def tracked_part_contact(
    robot: GripperTrack, parts: list[TrackedPart], offsets: np.ndarray, fps: float, limits: TrackingThresholds
) -> np.ndarray:
    """The raw contact bit of a gripper robot: some part is grasped, pushed or holds it back (module docstring).

    The parts' centres are smoothed here (tracker noise) before any distance or speed is taken.
    """
    held_back = (np.linalg.norm(robot.command - robot.tool, axis=1), np.linalg.norm(robot.velocity, axis=1))
    contact = np.zeros(len(robot.tool), dtype=bool)
    for part in parts:
        own = part.limits or limits
        smoothed = TrackedPart(smooth_within_episodes(part.centre, offsets, own.window), part.rotation, part.half)
        gap = box_gap(robot.tool, smoothed)
        fits = robot.opening <= width_along(smoothed, robot.finger_axis) + own.grasp_margin
        moving = speed_within_episodes(smoothed.centre, offsets, own.span, fps) >= own.speed
        contact |= ((gap < own.grasp_gap) & fits) | ((gap < own.near) & moving)
        contact |= (gap < own.held_near) & (held_back[0] > own.held_error) & (held_back[1] < own.held_speed)
    return contact

"""Block2D's constants and geometry: what the world and its primitives and keyboard player all read.

Pure numpy (no pymunk), so ``worlds/block2d/primitives.py`` reads the world's facts without importing
the env (``worlds/block2d/env.py``), and the env imports them from here too.
"""

from __future__ import annotations

import numpy as np

# --- World constants (docs/reference.md, 'Block2D world') --------------------------------
WORLD_SIZE = 400.0  # px, square box
GRAVITY = (0.0, -100.0)  # px/s^2
DAMPING = 0.75  # fraction of velocity kept per second
DT = 0.1  # s, one env step (10 Hz)
SUBSTEP = 1.0 / 250.0  # s, pymunk step
SUBSTEPS = round(DT / SUBSTEP)
WALL_RADIUS = 3.0
WALL_FRICTION = 0.4
LEDGES = (((0.0, 250.0), (100.0, 250.0)), ((300.0, 150.0), (400.0, 150.0)), ((200.0, 300.0), (300.0, 300.0)))
EGO_SIZE = 40.0
EGO_FRICTION = 0.2
BLOCK_FRICTION = 0.2
BLOCK_CORNER_RADIUS = 3.0
BLOCK_SIZE_RANGE = ((30.0, 30.0), (60.0, 80.0))  # (w, h) lower, upper
BLOCK_MASS_RANGE = (5.0, 15.0)  # randomised as the paper states; documented choice around the code's 10
RELEASED_BLOCK_MASS = 10.0
BLOCK_MAX_SPEED = 100.0  # px/s, the released code clips dynamic bodies every physics update
SETTLE_STEPS = 30  # env steps of settling at reset
MAX_START_ANGLE = np.pi / 10
AT_REST_SPEED = 1.0  # px/s: a settled block reads 0 (task starts above it are redrawn)
AT_REST_SPIN = 0.01  # rad/s
# Start cells: 6 x 2 grid of 50 px cells near the bottom, centre = cell * 50 + (20, 40).
START_CELLS = [(i, j) for i in range(6) for j in range(2)]
# Control (docs/reference.md, 'Waypoint actions and the P-law').
KP = np.array([1.5, 5.0])
MAX_SPEED = 150.0  # px/s per axis
GRAB_THRESHOLD = 0.25
TETHER_REACH = 1.5  # x max(ego size, block size)
TETHER_MAX_FORCE = 10_000.0
RECOIL_IMPULSE = 50_000.0  # "too much force" guard on the ego
EGO_COLLISION_TYPE, BLOCK_COLLISION_TYPE = 1, 2
# Evaluation (docs/reference.md, 'Evaluation').
POSITION_TOLERANCE = 15.0  # px
ANGLE_TOLERANCE = np.deg2rad(15.0)
EXTRA_EVAL_STEPS = 50
GOAL_ATTEMPTS = 200


def wrap_angle(angle):
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi


def rotated_box_bounds(pos, size, angle) -> np.ndarray:
    """Axis-aligned (left, right, bottom, top) bounds of a box of ``size`` rotated by ``angle``."""
    c, s = abs(np.cos(angle)), abs(np.sin(angle))
    half_w = (size[0] * c + size[1] * s) / 2
    half_h = (size[0] * s + size[1] * c) / 2
    return np.array([pos[0] - half_w, pos[0] + half_w, pos[1] - half_h, pos[1] + half_h], dtype=np.float64)


def box_corners(pos, size, angle) -> np.ndarray:
    """Corners (..., 4, 2) of boxes of ``size`` centred at ``pos``, turned by ``angle``: one box, or arrays of boxes."""
    local = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * (np.asarray(size, dtype=float)[..., None, :] / 2)
    c, s = np.cos(angle)[..., None], np.sin(angle)[..., None]
    turned = np.stack([local[..., 0] * c - local[..., 1] * s, local[..., 0] * s + local[..., 1] * c], axis=-1)
    return turned + np.asarray(pos, dtype=float)[..., None, :]


def quad_gap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance between convex quadrilaterals ``a`` and ``b`` (N, 4, 2); 0 where they overlap.

    Overlap by the separating-axis test on both quads' edge normals; otherwise the nearest
    corner-to-edge distance, which is the distance of two disjoint convex polygons.
    """
    gap = np.full(len(a), np.inf)
    overlap = np.ones(len(a), dtype=bool)
    for p, q in ((a, b), (b, a)):
        for j in range(4):
            start, edge = q[:, j], q[:, (j + 1) % 4] - q[:, j]
            along = np.clip(np.einsum("nkd,nd->nk", p - start[:, None], edge) / (edge * edge).sum(-1)[:, None], 0, 1)
            nearest = start[:, None] + along[..., None] * edge[:, None]
            gap = np.minimum(gap, np.linalg.norm(p - nearest, axis=-1).min(axis=1))
            normal = np.stack([-edge[:, 1], edge[:, 0]], axis=-1)
            pa, pb = np.einsum("nkd,nd->nk", a, normal), np.einsum("nkd,nd->nk", b, normal)
            overlap &= (pa.max(1) >= pb.min(1)) & (pb.max(1) >= pa.min(1))
    return np.where(overlap, 0.0, gap)

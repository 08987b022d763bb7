"""The Panda worlds' simulation parameters and tabletop: slab, four walls, optional four platforms (pybullet).

Released values: docs/reference.md, '3D simulation' and 'Table, walls and platforms'. The robot
passes through the walls and platforms (``PandaRobot.pass_through``); objects do not.
"""

from __future__ import annotations

import contextlib
import os
import sys

import numpy as np
import pybullet

# --- Simulation (docs/reference.md, '3D simulation') -------------------------------------
TIME_STEP = 0.02  # s per stepSimulation
FRAME_SKIP = 5  # stepSimulation calls per env step -> 10 Hz control, 50 Hz torque updates
DT = TIME_STEP * FRAME_SKIP
NUM_SUBSTEPS = 40  # pybullet internal substeps (0.5 ms)
SOLVER_ITERATIONS = 40
GRAVITY = -9.81
SETTLE_SIM_STEPS = 10  # stepSimulation calls after a reset (released code)
START_SETTLE_STEPS = 5  # extra env steps holding still, so the box is at rest when the episode starts

# --- Table, walls, platforms ('Table, walls and platforms') --------------------------------
TABLE_TOP_Z = 0.285
SLAB_CENTER = (0.42, -0.10, TABLE_TOP_Z - 0.015)
SLAB_HALF_EXTENTS = (0.30, 0.45, 0.015)
SURFACE_CENTER = np.array([0.420, 0.1278, TABLE_TOP_Z])
SURFACE_BOUNDS = np.array([0.6128, 0.4556])  # usable half of the table nearest the robot (x, y lengths)
SURFACE_FRICTION = 0.4
WALL_THICKNESS, WALL_HEIGHT, WALL_Z_OFFSET = 0.02, 0.16, 0.04
PLATFORM_WIDTH, PLATFORM_HEIGHT, PLATFORM_Z_OFFSET = 0.08, 0.16 / 3, 0.04 / 3
PLATFORM_TOP_Z = TABLE_TOP_Z + PLATFORM_Z_OFFSET + PLATFORM_HEIGHT / 2  # 0.04 m above the surface
START_FRACTION_FLAT, START_FRACTION_PLATFORMS = 0.7, 0.5  # central part of the surface objects start in
START_FRACTION_MUG = 0.45  # the mug on the platforms tabletop
FALL_MARGIN = 0.05  # m: an object this far below the surface or outside the walls has escaped


@contextlib.contextmanager
def quiet_stdout():
    """Silence C-level prints to stdout (pybullet's connection and "switched solver" banners)."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 1)
            yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def set_engine_parameters(b, num_substeps: int = NUM_SUBSTEPS) -> None:
    """Released values (docs/reference.md, '3D simulation'), set on every build.

    ``resetSimulation`` would silently restore 50 iterations.
    """
    b.setPhysicsEngineParameter(
        fixedTimeStep=TIME_STEP,
        numSubSteps=num_substeps,
        numSolverIterations=SOLVER_ITERATIONS,
        globalCFM=1e-6,
        enableConeFriction=1,
        contactBreakingThreshold=0.001,
        allowedCcdPenetration=0.0,
    )
    with quiet_stdout():  # resetSimulation restores the default solver; pybullet prints on every switch
        b.setPhysicsEngineParameter(constraintSolverType=pybullet.CONSTRAINT_SOLVER_LCP_DANTZIG)
    b.setGravity(0.0, 0.0, GRAVITY)


def static_box(b, centre, half_extents, color, released_contact: bool = True) -> int:
    """A static box with the released surface friction.

    ``released_contact``: the released table's contact stiffness 1.0 and damping 0.9 (the block
    worlds' table, walls and platforms). So soft a contact holds a resting object only while the
    LCP Dantzig solve succeeds: with the sequential-impulse solver a resting block sinks through it
    within 3 steps (measured), and when the Dantzig solve fails, as it does while the Panda's hand
    presses Playroom3D's cabinet door, Bullet falls back to that solver for the step and the block
    drops through the desk (docs/notes.md, "Blocks through the desk"). False keeps pybullet's
    default (ERP) contact, which holds under either solver.
    """
    collision = b.createCollisionShape(pybullet.GEOM_BOX, halfExtents=list(half_extents))
    visual = b.createVisualShape(pybullet.GEOM_BOX, halfExtents=list(half_extents), rgbaColor=color)
    # A static rigid body rather than a fixed-base multibody: its solver terms are exact zeros either way
    # (bit-identical trajectories, checked), but Bullet no longer integrates and re-bounds it 200x a step.
    body = b.createMultiBody(0.0, collision, visual, list(centre), useMaximalCoordinates=True)
    contact = {"contactStiffness": 1.0, "contactDamping": 0.9} if released_contact else {}
    friction = SURFACE_FRICTION
    b.changeDynamics(body, -1, lateralFriction=friction, rollingFriction=friction, spinningFriction=friction, **contact)
    return body


def platform_boxes() -> list[tuple[np.ndarray, np.ndarray]]:
    """(centre, half extents) of the four platforms along the inside of the walls."""
    cx, cy, z = SURFACE_CENTER
    bx, by = SURFACE_BOUNDS / 2
    w, zc = PLATFORM_WIDTH / 2, z + PLATFORM_Z_OFFSET
    h = PLATFORM_HEIGHT / 2
    return [
        (np.array([cx, cy + by - w, zc]), np.array([bx, w, h])),
        (np.array([cx, cy - by + w, zc]), np.array([bx, w, h])),
        (np.array([cx + bx - w, cy, zc]), np.array([w, by, h])),
        (np.array([cx - bx + w, cy, zc]), np.array([w, by, h])),
    ]


class Tabletop:
    """The walled table of the Panda worlds, with or without the four platforms."""

    def __init__(self, platforms: bool = False, start_fraction: float | None = None):
        self.platforms = platforms
        default = START_FRACTION_PLATFORMS if platforms else START_FRACTION_FLAT
        self.start_fraction = default if start_fraction is None else start_fraction

    def build(self, b) -> tuple[int, list[int]]:
        """Slab, four walls on the surface edges, optional four platforms: (table id, wall and platform ids)."""
        table = static_box(b, SLAB_CENTER, SLAB_HALF_EXTENTS, [0.72, 0.6, 0.45, 1])
        cx, cy, z = SURFACE_CENTER
        bx, by = SURFACE_BOUNDS / 2
        t, h, zc = WALL_THICKNESS / 2, WALL_HEIGHT / 2, z + WALL_Z_OFFSET
        walls = [((cx, cy + by, zc), (bx, t, h)), ((cx, cy - by, zc), (bx, t, h)),
                 ((cx + bx, cy, zc), (t, by, h)), ((cx - bx, cy, zc), (t, by, h))]  # fmt: skip
        walls = [static_box(b, c, e, [0.5, 0.5, 0.5, 1]) for c, e in walls]
        if self.platforms:
            walls += [static_box(b, c, e, [0.45, 0.55, 0.7, 1]) for c, e in platform_boxes()]
        return table, walls

    def start_area(self) -> tuple[np.ndarray, np.ndarray]:
        """Low and high xy corners of the object start box (docs/reference.md, '3D object and robot start')."""
        half = self.start_fraction * SURFACE_BOUNDS / 2
        return SURFACE_CENTER[:2] - half, SURFACE_CENTER[:2] + half

    @staticmethod
    def outside(pos: np.ndarray) -> bool:
        """An object at ``pos`` fell off the table or left the walls."""
        outside = np.any(np.abs(pos[0:2] - SURFACE_CENTER[0:2]) > SURFACE_BOUNDS / 2 + FALL_MARGIN)
        return bool(outside or pos[2] < TABLE_TOP_Z - FALL_MARGIN)

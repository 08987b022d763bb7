"""What stands on the Panda worlds' table: one object per world, behind one small interface.

A world's object draws its start from the world's rng, builds its pybullet bodies, reports its
state vector (``environment_state``) and says what success compares. Today there is the box of
the Block3D worlds; a mug (Mug3D-Platforms) or a drawer and cabinet (Playroom3D) would each be
one more class here with the same methods (docs/adding_a_world.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet

from plato_lerobot.envs.panda.geometry import euler_to_quat, quat_angle
from plato_lerobot.envs.panda.scene import TABLE_TOP_Z

# --- The box ('3D object and robot start') ------------------------------------------------
BOX_SIZE_RANGE = (0.025, 0.055)  # each side, m
BOX_MASS_RANGE = (0.05, 0.15)  # kg, randomised as the paper says
RELEASED_BOX_MASS = 0.1  # what the released code simulates (fixed_mass=True)
BOX_YAW_RANGE = (-np.pi / 4, np.pi / 4)
MAX_START_TILT = np.deg2rad(5.0)
BOX_COLOR = [0.85, 0.25, 0.2, 1]


@dataclass(frozen=True)
class BoxStart:
    """A box start: position, yaw, side lengths, mass."""

    pos: tuple[float, float, float]
    yaw: float
    size: tuple[float, float, float]
    mass: float


class Box:
    """A randomised box: side lengths, mass, yaw; ``environment_state`` is position, velocity, Euler, angular velocity, size."""

    def __init__(self):
        self.bullet = None
        self.body: int | None = None
        self.size = np.zeros(3, np.float32)
        self.mass = 0.0

    @staticmethod
    def draw_start(rng: np.random.Generator, low: np.ndarray, high: np.ndarray, fixed_mass: bool) -> BoxStart:
        """Sides, position in [low, high], yaw and mass, drawn in that order."""
        size = rng.uniform(*BOX_SIZE_RANGE, size=3)
        xy = rng.uniform(low, high)
        yaw = float(rng.uniform(*BOX_YAW_RANGE))
        mass = RELEASED_BOX_MASS if fixed_mass else float(rng.uniform(*BOX_MASS_RANGE))
        pos = (float(xy[0]), float(xy[1]), float(TABLE_TOP_Z + size[2] / 2 + 0.001))
        return BoxStart(pos, yaw, tuple(float(s) for s in size), mass)

    def build(self, b, start: BoxStart) -> int:
        self.bullet = b
        half = [s / 2 for s in start.size]
        collision = b.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half)
        visual = b.createVisualShape(pybullet.GEOM_BOX, halfExtents=half, rgbaColor=BOX_COLOR)
        orn = b.getQuaternionFromEuler([0.0, 0.0, start.yaw])
        self.body = b.createMultiBody(start.mass, collision, visual, list(start.pos), orn)
        self.size = np.asarray(start.size, np.float32)
        self.mass = start.mass
        return self.body

    def state(self) -> np.ndarray:
        b = self.bullet
        pos, quat = b.getBasePositionAndOrientation(self.body)
        vel, angvel = b.getBaseVelocity(self.body)
        return np.array([*pos, *vel, *b.getEulerFromQuaternion(quat), *angvel, *self.size], np.float32)

    @staticmethod
    def position(state: np.ndarray) -> np.ndarray:
        return state[0:3]

    @staticmethod
    def is_settled(state: np.ndarray) -> bool:
        """Upright (within 5 degrees) and resting on the surface: a valid start."""
        tilt = quat_angle(euler_to_quat(state[6:9]), euler_to_quat([0, 0, state[8]]))
        on_surface = abs(state[2] - (TABLE_TOP_Z + state[14] / 2)) < 0.005
        return tilt < MAX_START_TILT and on_surface

    @staticmethod
    def position_error(state: np.ndarray, goal: np.ndarray) -> float:
        return np.linalg.norm(state[0:3] - goal[0:3])

    @staticmethod
    def angle_error(state: np.ndarray, goal: np.ndarray) -> float:
        """Geodesic angle between the box's and the goal's orientations."""
        return quat_angle(euler_to_quat(state[6:9]), euler_to_quat(goal[6:9]))

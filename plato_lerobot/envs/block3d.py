"""Both 3D block worlds in one import: ``from plato_lerobot.envs.block3d import Block3DFlatEnv, Block3DPlatformsEnv``."""

from plato_lerobot.envs.block3d_flat import Block3DFlatEnv
from plato_lerobot.envs.block3d_platforms import Block3DPlatformsEnv

__all__ = ["Block3DFlatEnv", "Block3DPlatformsEnv"]

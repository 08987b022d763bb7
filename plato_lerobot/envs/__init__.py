"""The worlds. Importing this registers their gymnasium ids (cheap: no physics is imported)."""

import gymnasium as gym

# world name (as used by the CLIs and LeRobot env types ``plato_<name>``) -> gymnasium id
WORLDS = {
    "block2d": "plato/Block2D-v0",
    "block3d_flat": "plato/Block3D-Flat-v0",
    "block3d_platforms": "plato/Block3D-Platforms-v0",
}

if "plato/Block2D-v0" not in gym.registry:
    gym.register(id="plato/Block2D-v0", entry_point="plato_lerobot.envs.block2d:Block2DEnv")
if "plato/Block3D-Flat-v0" not in gym.registry:
    gym.register(id="plato/Block3D-Flat-v0", entry_point="plato_lerobot.envs.block3d_flat:Block3DFlatEnv")
if "plato/Block3D-Platforms-v0" not in gym.registry:
    gym.register(id="plato/Block3D-Platforms-v0", entry_point="plato_lerobot.envs.block3d_platforms:Block3DPlatformsEnv")

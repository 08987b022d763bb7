"""Gaussian training noise on chosen state keys (``--policy.state_noise_std``, ``--policy.state_noise_keys``).

Every method of the package has the two fields: PLATO, Play-LMP and Play-GCBC (``PlayConfig``)
and the goal-conditioned ACT / Diffusion Policy (``gc_act`` / ``gc_diffusion``). The noise is
added to the *normalised* inputs of a training batch only (never at evaluation), so one std fits
every entry: with MEAN_STD normalisation (the play methods, ``gc_act``) it is a fraction of each
entry's dataset standard deviation, with MIN_MAX (``gc_diffusion``) of its half range. The action
targets are never noised. 0 (the default) leaves training exactly as without the option.

For world-side noise on what the policy observes at evaluation, see ``--env.object_noise_std``
(``plato_lerobot/worlds/lerobot_envs.py``).
"""

from __future__ import annotations

import numpy as np

from plato_lerobot.features import OBS_ENV_STATE, OBS_GOAL, OBS_STATE

NOISE_KEYS = (OBS_STATE, OBS_ENV_STATE, OBS_GOAL)
DEFAULT_NOISE_KEYS = (OBS_STATE, OBS_ENV_STATE)


def check_noise_options(std: float, keys: list[str]) -> None:
    """Raise ValueError for a negative std or a key that is not one of :data:`NOISE_KEYS`."""
    if std < 0.0:
        raise ValueError(f"state_noise_std must be >= 0, got {std}.")
    unknown = [key for key in keys if key not in NOISE_KEYS]
    if unknown:
        raise ValueError(f"state_noise_keys {unknown} unknown: choose among {list(NOISE_KEYS)}.")


def gaussian(like, std: float, rng: np.random.Generator):
    """std x N(0, 1) noise of ``like``'s shape, dtype and device (a tensor), drawn from ``rng`` (reproducible)."""
    import torch

    noise = rng.standard_normal(tuple(like.shape), dtype=np.float32) * np.float32(std)
    return torch.from_numpy(noise).to(device=like.device, dtype=like.dtype)

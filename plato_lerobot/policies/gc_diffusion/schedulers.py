"""DDPM / DDIM noise schedulers for LeRobot's Diffusion Policy when ``diffusers`` is not installed.

LeRobot's ``DiffusionModel`` takes its noise scheduler from ``diffusers`` (``lerobot[diffusion]``)
and uses four things of it: ``config.num_train_timesteps``, ``add_noise``, ``set_timesteps`` /
``timesteps`` and ``step(...).prev_sample``. With ``diffusers`` installed (``pip install -e
'.[diffusion]'``) ``gc_diffusion`` uses diffusers' own classes, exactly as ``--policy.type=diffusion``
does; without it, these two classes stand in. They implement the same formulas with diffusers'
defaults (``timestep_spacing="leading"``, ``steps_offset=0``; DDPM ``variance_type="fixed_small"``;
DDIM ``eta=0``, ``set_alpha_to_one=True``) for the beta schedules ``linear`` and
``squaredcos_cap_v2``; ``tests/test_gc_baselines.py`` checks them against closed forms.
"""

from __future__ import annotations

import math
from contextlib import contextmanager
from dataclasses import dataclass
from types import SimpleNamespace

import torch
from torch import Tensor


def betas(schedule: str, steps: int, beta_start: float, beta_end: float) -> Tensor:
    if schedule == "linear":
        return torch.linspace(beta_start, beta_end, steps, dtype=torch.float32)
    if schedule == "squaredcos_cap_v2":  # Nichol & Dhariwal's cosine schedule, betas capped at 0.999
        def alpha_bar(t: float) -> float:
            return math.cos((t + 0.008) / 1.008 * math.pi / 2) ** 2

        return torch.tensor([min(1 - alpha_bar((i + 1) / steps) / alpha_bar(i / steps), 0.999) for i in range(steps)],
                            dtype=torch.float32)
    raise ValueError(f"beta_schedule {schedule!r} is not supported without diffusers (linear, squaredcos_cap_v2).")


@dataclass
class SchedulerOutput:
    prev_sample: Tensor


class _Scheduler:
    def __init__(self, num_train_timesteps: int = 1000, beta_start: float = 1e-4, beta_end: float = 0.02,
                 beta_schedule: str = "linear", clip_sample: bool = True, clip_sample_range: float = 1.0,
                 prediction_type: str = "epsilon"):
        if prediction_type not in ("epsilon", "sample"):
            raise ValueError(f"prediction_type {prediction_type!r} is not supported (epsilon, sample).")
        self.config = SimpleNamespace(num_train_timesteps=num_train_timesteps, beta_schedule=beta_schedule,
                                      clip_sample=clip_sample, clip_sample_range=clip_sample_range,
                                      prediction_type=prediction_type)
        self.betas = betas(beta_schedule, num_train_timesteps, beta_start, beta_end)
        self.alphas_cumprod = torch.cumprod(1.0 - self.betas, dim=0)
        self.num_inference_steps = num_train_timesteps
        self.timesteps = torch.arange(num_train_timesteps - 1, -1, -1)

    def add_noise(self, original: Tensor, noise: Tensor, timesteps: Tensor) -> Tensor:
        ac = self.alphas_cumprod.to(original.device)[timesteps.to(original.device)].to(original.dtype)
        shape = (-1,) + (1,) * (original.dim() - 1)
        return ac.sqrt().view(shape) * original + (1 - ac).sqrt().view(shape) * noise

    def set_timesteps(self, num_inference_steps: int, device=None) -> None:
        train = self.config.num_train_timesteps
        if num_inference_steps > train:
            raise ValueError(f"num_inference_steps ({num_inference_steps}) > num_train_timesteps ({train}).")
        self.num_inference_steps = num_inference_steps
        ratio = train // num_inference_steps
        self.timesteps = (torch.arange(num_inference_steps) * ratio).flip(0).to(device or "cpu")

    def _alphas(self, t: int) -> tuple[float, float, int]:
        prev = t - self.config.num_train_timesteps // self.num_inference_steps
        ac = self.alphas_cumprod
        return float(ac[t]), (float(ac[prev]) if prev >= 0 else 1.0), prev

    def _x0_eps(self, model_output: Tensor, sample: Tensor, alpha_t: float) -> tuple[Tensor, Tensor]:
        if self.config.prediction_type == "epsilon":
            eps = model_output
            x0 = (sample - math.sqrt(1 - alpha_t) * eps) / math.sqrt(alpha_t)
        else:
            x0 = model_output
            eps = (sample - math.sqrt(alpha_t) * x0) / math.sqrt(1 - alpha_t)
        if self.config.clip_sample:
            r = self.config.clip_sample_range
            x0 = x0.clamp(-r, r)
        return x0, eps


class DDPMScheduler(_Scheduler):
    """Ancestral DDPM sampling (posterior mean plus the fixed-small variance)."""

    def step(self, model_output: Tensor, timestep, sample: Tensor, generator: torch.Generator | None = None,
             **_) -> SchedulerOutput:
        t = int(timestep)
        alpha_t, alpha_prev, _ = self._alphas(t)
        x0, _ = self._x0_eps(model_output, sample, alpha_t)
        current_alpha = alpha_t / alpha_prev
        current_beta = 1 - current_alpha
        mean = (math.sqrt(alpha_prev) * current_beta / (1 - alpha_t)) * x0 + (
            math.sqrt(current_alpha) * (1 - alpha_prev) / (1 - alpha_t)) * sample
        if t > 0:
            variance = max((1 - alpha_prev) / (1 - alpha_t) * current_beta, 1e-20)
            noise = torch.randn(sample.shape, generator=generator, device=sample.device, dtype=sample.dtype)
            mean = mean + math.sqrt(variance) * noise
        return SchedulerOutput(mean)


class DDIMScheduler(_Scheduler):
    """Deterministic DDIM sampling (eta = 0)."""

    def step(self, model_output: Tensor, timestep, sample: Tensor, generator: torch.Generator | None = None,
             **_) -> SchedulerOutput:
        alpha_t, alpha_prev, _ = self._alphas(int(timestep))
        x0, eps = self._x0_eps(model_output, sample, alpha_t)
        return SchedulerOutput(math.sqrt(alpha_prev) * x0 + math.sqrt(1 - alpha_prev) * eps)


def diffusers_available() -> bool:
    from lerobot.utils.import_utils import _diffusers_available

    return bool(_diffusers_available)


@contextmanager
def schedulers_for_lerobot_diffusion():
    """While LeRobot's ``DiffusionPolicy`` is built: these schedulers in place of diffusers' if it is missing.

    LeRobot's module checks for diffusers (``require_package``) and names the scheduler classes at
    module level; both are swapped for the duration of the construction only, so an installed
    diffusers is never overridden and nothing else of LeRobot changes.
    """
    if diffusers_available():
        yield
        return
    from lerobot.policies.diffusion import modeling_diffusion as module

    saved = module.require_package, module.DDPMScheduler, module.DDIMScheduler
    original_require = saved[0]

    def require_package(name, *args, **kwargs):
        if name != "diffusers":
            return original_require(name, *args, **kwargs)

    module.require_package, module.DDPMScheduler, module.DDIMScheduler = require_package, DDPMScheduler, DDIMScheduler
    try:
        yield
    finally:
        module.require_package, module.DDPMScheduler, module.DDIMScheduler = saved

"""``--policy.type=gc_diffusion``: LeRobot's Diffusion Policy config with a goal, sized for Block2D."""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs import NormalizationMode, PreTrainedConfig
from lerobot.policies.diffusion.configuration_diffusion import DiffusionConfig

from plato_lerobot.policies.common.goal_config import GoalConditioning


@PreTrainedConfig.register_subclass("gc_diffusion")
@dataclass
class GCDiffusionConfig(GoalConditioning, DiffusionConfig):
    """Diffusion Policy (LeRobot's ``DiffusionConfig``, every field works as ``--policy.<field>``) plus a goal.

    The goal fields are documented in :class:`~plato_lerobot.policies.common.goal_config.GoalConditioning`.
    Defaults that differ from ``DiffusionConfig`` and why:

    Attributes:
        n_obs_steps, horizon, n_action_steps: 2 / 16 / 8, Diffusion Policy's low-dimensional PushT
            setting (LeRobot's are 2 / 64 / 32 in 0.6.1): a 16-step (1.6 s) chunk at 10 Hz spans a reach
            or push stage of Block2D's 30-100 step goal demos, and 8 steps (0.8 s) run before the next
            denoising (4 / 8 / 12 read 30.7 / 32.5 / 34.6 % at 384k samples over 2 seeds with
            ``down_dims`` (64, 128, 256), one seed's noise apart:
            docs/results/block2d_cpu_lerobot_changepoint.md). ``horizon`` must be a multiple of
            2 ** len(down_dims).
        drop_n_last_frames: 7 = horizon - n_action_steps - n_obs_steps + 1 (as LeRobot's).
        down_dims: (128, 256, 512) instead of (512, 1024, 2048): a 13-D condition and a 3-D action
            (Block2D) need no 250M-parameter U-Net on a CPU. (64, 128, 256) makes a batch-64 CPU step
            3x faster (0.41 against 1.29 s); the learning curve to 1.15M samples used it
            (docs/results/block2d_cpu_lerobot_learning_curve.json); what it costs at equal samples
            is not measured.
        noise_scheduler_type, num_inference_steps: DDIM with 10 denoising steps per chunk (training
            still uses the 100-step DDPM noise levels): a rollout costs 10 U-Net passes per 8 steps instead
            of 100.
        normalization_mapping: Diffusion's MIN_MAX for STATE and ACTION, plus ``ENV: MIN_MAX`` (its own
            mapping has no ENV entry, so the object state would reach the U-Net in pixels).
    """

    n_obs_steps: int = 2
    horizon: int = 16
    n_action_steps: int = 8
    drop_n_last_frames: int = 7
    down_dims: tuple[int, ...] = (128, 256, 512)
    noise_scheduler_type: str = "DDIM"
    num_inference_steps: int | None = 10
    pretrained_backbone_weights: str | None = None
    normalization_mapping: dict[str, NormalizationMode] = field(
        default_factory=lambda: {
            "VISUAL": NormalizationMode.MEAN_STD,
            "STATE": NormalizationMode.MIN_MAX,
            "ENV": NormalizationMode.MIN_MAX,
            "ACTION": NormalizationMode.MIN_MAX,
        }
    )

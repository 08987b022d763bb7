"""``--policy.type=gc_act``: LeRobot's ACT config with a goal, sized for Block2D's low-dimensional play."""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs import NormalizationMode, PreTrainedConfig
from lerobot.policies.act.configuration_act import ACTConfig

from plato_lerobot.policies.common.goal_config import GoalConditioning


@PreTrainedConfig.register_subclass("gc_act")
@dataclass
class GCACTConfig(GoalConditioning, ACTConfig):
    """ACT (LeRobot's ``ACTConfig``, every field of it works as ``--policy.<field>``) plus a goal.

    The goal fields (``goal_source``, ``hindsight_horizon``, ``state_noise_std``,
    ``state_noise_keys``) are documented in :class:`~plato_lerobot.policies.common.goal_config.GoalConditioning`.
    Defaults that differ from ``ACTConfig`` and why:

    Attributes:
        chunk_size: 20 steps (2 s at 10 Hz) instead of 100 (2 s at ALOHA's 50 Hz). Block2D's goal
            demos take 30-100 steps; a 20-step chunk covers one reach or push stage, the same span
            as the play methods' window H = 20 and replanning every 20 steps.
        n_action_steps: 10: half a chunk is executed before ACT predicts again (every second),
            so a push reacts to where the block went within 1 s; 20 (open loop for a whole chunk)
            and 1 (with ``temporal_ensemble_coeff``) are the two ends. Measured at 384k samples, 2 seeds, width 128:
            5 / 10 / 20 read 28.6 / 30.4 / 30.0 %, one seed's noise apart
            (docs/results/block2d_cpu_lerobot_changepoint.md).
        dim_model, dim_feedforward, n_heads: 256 / 1024 / 8 instead of 512 / 3200 / 8: three input
            tokens (latent, robot state, object state + goal) need no ALOHA-sized transformer, and
            one CPU core trains it at tens of samples per second. On a CPU, 128 / 512 makes a batch-64
            step 4x faster (0.25 against 1.01 s); the learning curve to 1.15M samples used it and was
            still rising (docs/results/block2d_cpu_lerobot_learning_curve.json), so ACT here wants
            samples more than width; what 128 costs at equal samples is not measured.
        n_encoder_layers, n_decoder_layers, n_vae_encoder_layers, latent_dim, kl_weight: ACT's
            (4, 1, 4, 32, 10).
        normalization_mapping: ACT's, plus ``ENV: MEAN_STD``. ACT's own mapping has no ENV entry, so
            ``observation.environment_state`` would reach the network in pixels; the goal
            (``observation.goal``, a STATE feature) is normalised with its own statistics.
        optimizer_lr: 1e-4 (ACT's 1e-5 is for fine-grained ALOHA at batch 8 with a ResNet
            backbone; there is no backbone here).
        pretrained_backbone_weights: None (no images: no backbone is built, nothing is downloaded).
    """

    chunk_size: int = 20
    n_action_steps: int = 10
    dim_model: int = 256
    n_heads: int = 8
    dim_feedforward: int = 1024
    pretrained_backbone_weights: str | None = None
    optimizer_lr: float = 1e-4
    normalization_mapping: dict[str, NormalizationMode] = field(
        default_factory=lambda: {
            "VISUAL": NormalizationMode.MEAN_STD,
            "STATE": NormalizationMode.MEAN_STD,
            "ENV": NormalizationMode.MEAN_STD,
            "ACTION": NormalizationMode.MEAN_STD,
        }
    )

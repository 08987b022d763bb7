"""PLATO (Belkhale et al., CoRL 2022): interaction-conditioned latent plans.

Registered types: ``plato`` and its two ablations, ``plato_pre`` (posterior also encodes the
pre-interaction window) and ``plato_r`` (prior also sees the robot state), which are PLATO
with other defaults so that ``--policy.type=plato_pre`` works.
"""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.configs import PreTrainedConfig

from plato_lerobot.policies.common.config import GOAL_MODES, LatentPlanConfig


@PreTrainedConfig.register_subclass("plato")
@dataclass
class PlatoConfig(LatentPlanConfig):
    """PLATO; defaults are the paper's Block2D (scripted) values (docs/reference.md, 'Hyper-parameters').

    Attributes:
        soft_boundary: S, how far the interaction window may start before contact and end after
            it; None means H / 2 (paper and README; docs/reference.md, 'Window sampling').
        init_soft_boundary: S_init, how far the pre-interaction window may reach into contact;
            None means S (the released code's default).
        goal_mode: ``released_code`` (default, the released code's rule): each window is conditioned on its own
            last frame, so goals include states during and right after contact (a lifted block in
            the air, as in the evaluation's goals); ``paper``: o_g drawn from the post-interaction
            region, at or after the interaction window's last frame, and shared by both windows.
            The released rule scored higher on Block2D (docs/notes.md, "Block2D results").
        pre_interaction_weight: alpha, weight of the pre-interaction L1 (the code's
            ``beta_init`` = 1).
        posterior_encodes_pre: PLATO-PRE ablation: the posterior reads tau^(-) then tau^(i).
        prior_sees_robot: PLATO-R ablation: the prior also gets the robot state r_1.
    """

    soft_boundary: int | None = None
    init_soft_boundary: int | None = None
    goal_mode: str = "released_code"
    pre_interaction_weight: float = 1.0
    posterior_encodes_pre: bool = False
    prior_sees_robot: bool = False

    def __post_init__(self):
        super().__post_init__()
        if self.goal_mode not in GOAL_MODES:
            raise ValueError(f"goal_mode must be one of {GOAL_MODES}, got {self.goal_mode!r}.")
        if self.soft_boundary is None:
            self.soft_boundary = self.horizon // 2
        if self.init_soft_boundary is None:
            self.init_soft_boundary = self.soft_boundary


@PreTrainedConfig.register_subclass("plato_pre")
@dataclass
class PlatoPreConfig(PlatoConfig):
    """PLATO-PRE ablation (docs/reference.md, 'Ablations'): the posterior also encodes the pre-interaction window."""

    posterior_encodes_pre: bool = True


@PreTrainedConfig.register_subclass("plato_r")
@dataclass
class PlatoRConfig(PlatoConfig):
    """PLATO-R ablation (docs/reference.md, 'Ablations'): the prior also receives the robot state r_1."""

    prior_sees_robot: bool = True

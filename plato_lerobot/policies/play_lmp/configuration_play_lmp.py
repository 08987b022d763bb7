"""Play-LMP (Lynch et al., 2019) as the paper's baseline: latent plans over random play windows."""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.configs import PreTrainedConfig

from plato_lerobot.policies.common.config import LatentPlanConfig


@PreTrainedConfig.register_subclass("play_lmp")
@dataclass
class PlayLMPConfig(LatentPlanConfig):
    """Play-LMP; defaults are the paper's Block2D (scripted) values (docs/reference.md, 'Hyper-parameters').

    Windows of H steps inside an episode (``window_sampling``), goal = the window's last object
    state; the posterior encodes the window's states, the prior sees the full first state
    (robot and objects) and the goal.
    """

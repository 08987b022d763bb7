"""PLATO: a latent plan z inferred from the interaction window, trained to also explain the
approach to it (docs/reference.md, 'Window sampling', 'Networks', 'Losses').

Training sample: tau^(i) around a contact (soft boundary S), tau^(-) in the approach to it,
and o_g. The posterior encodes the states of tau^(i) (no actions), the prior sees the object
state at the start of tau^(i) and o_g, and the same reparameterised z conditions the policy on
both windows. At test time z comes from the prior on the current object state and the goal.
"""

# No postponed annotations here: LeRobot checks that __init__'s `config` annotation is the config class.
import numpy as np
import torch
from torch import Tensor

from plato_lerobot.policies.common.policy import PlayPolicy, TrainingSample
from plato_lerobot.policies.common.sampler import InteractionSampler, PlayFrames
from plato_lerobot.policies.common.world_layout import WorldLayoutCheck
from plato_lerobot.policies.plato.configuration_plato import PlatoConfig, PlatoPreConfig, PlatoRConfig


class PlatoPolicy(WorldLayoutCheck, PlayPolicy):
    config_class = PlatoConfig
    name = "plato"

    def __init__(self, config: PlatoConfig, dataset_stats=None, dataset_meta=None, **kwargs):
        super().__init__(config, dataset_stats=dataset_stats, dataset_meta=dataset_meta, **kwargs)

    @property
    def prior_sees_robot(self) -> bool:
        return self.config.prior_sees_robot

    def make_sampler(self, frames: PlayFrames) -> InteractionSampler:
        c = self.config
        return InteractionSampler(
            frames, c.horizon, c.soft_boundary, c.init_soft_boundary, c.goal_mode, c.mid_contact_goal
        )

    def draw(self, rng: np.random.Generator, batch_size: int) -> TrainingSample:
        d = self.sampler.sample(rng, batch_size)
        return TrainingSample(self.frames.windows(d.window, d.goal), self.frames.windows(d.pre_window, d.pre_goal))

    def posterior_input(self, sample: TrainingSample) -> Tensor:
        if self.config.posterior_encodes_pre:
            return torch.cat([sample.pre.states, sample.main.states], dim=1)
        return sample.main.states


class PlatoPrePolicy(PlatoPolicy):
    """``plato_pre``: PLATO whose config defaults to ``posterior_encodes_pre=True``."""

    config_class = PlatoPreConfig
    name = "plato_pre"

    def __init__(self, config: PlatoPreConfig, dataset_stats=None, dataset_meta=None, **kwargs):
        super().__init__(config, dataset_stats=dataset_stats, dataset_meta=dataset_meta, **kwargs)


class PlatoRPolicy(PlatoPolicy):
    """``plato_r``: PLATO whose config defaults to ``prior_sees_robot=True``."""

    config_class = PlatoRConfig
    name = "plato_r"

    def __init__(self, config: PlatoRConfig, dataset_stats=None, dataset_meta=None, **kwargs):
        super().__init__(config, dataset_stats=dataset_stats, dataset_meta=dataset_meta, **kwargs)

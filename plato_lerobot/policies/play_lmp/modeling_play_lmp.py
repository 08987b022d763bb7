"""Play-LMP: L = L1(pi on tau | z, o_H) + beta KL(q(z | tau) || p(z | s_1, o_H)) (docs/reference.md, 'Losses')."""

# No postponed annotations here: LeRobot checks that __init__'s `config` annotation is the config class.
import numpy as np

from plato_lerobot.policies.common.policy import PlayPolicy, TrainingSample
from plato_lerobot.policies.common.sampler import PlayFrames, WindowSampler
from plato_lerobot.policies.common.world_layout import WorldLayoutCheck
from plato_lerobot.policies.play_lmp.configuration_play_lmp import PlayLMPConfig


class PlayLMPPolicy(WorldLayoutCheck, PlayPolicy):
    config_class = PlayLMPConfig
    name = "play_lmp"

    def __init__(self, config: PlayLMPConfig, dataset_stats=None, dataset_meta=None, **kwargs):
        super().__init__(config, dataset_stats=dataset_stats, dataset_meta=dataset_meta, **kwargs)

    def make_sampler(self, frames: PlayFrames) -> WindowSampler:
        return WindowSampler(frames, self.config.horizon, self.config.window_sampling, self.config.mid_contact_goal)

    def draw(self, rng: np.random.Generator, batch_size: int) -> TrainingSample:
        d = self.sampler.sample(rng, batch_size)
        return TrainingSample(self.frames.windows(d.window, d.goal))

"""Play-GCBC: L = L1(pi on tau | o_H) on fixed-H play windows; flushes every 20 steps."""

# No postponed annotations here: LeRobot checks that __init__'s `config` annotation is the config class.
from plato_lerobot.policies.play_gcbc.configuration_play_gcbc import PlayGCBCConfig
from plato_lerobot.policies.play_lmp.modeling_play_lmp import PlayLMPPolicy


class PlayGCBCPolicy(PlayLMPPolicy):
    """Same windows as Play-LMP; with ``latent_dim`` absent the base policy has no encoders."""

    config_class = PlayGCBCConfig
    name = "play_gcbc"

    def __init__(self, config: PlayGCBCConfig, dataset_stats=None, dataset_meta=None, **kwargs):
        super().__init__(config, dataset_stats=dataset_stats, dataset_meta=dataset_meta, **kwargs)

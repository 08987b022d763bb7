"""Play-GCBC: goal-conditioned behaviour cloning on random play windows (no latent)."""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.configs import PreTrainedConfig

from plato_lerobot.policies.common.config import PlayConfig


@PreTrainedConfig.register_subclass("play_gcbc")
@dataclass
class PlayGCBCConfig(PlayConfig):
    """Play-GCBC; defaults are the paper's Block2D (scripted) values.

    Released network and settings: docs/reference.md, 'Networks', 'Hyper-parameters'.

    The 2-layer GRU (hidden 128) is followed by two hidden layers of ``policy_head_size``
    (the code's ``--policy_size``, default = hidden size) instead of LMP's one.
    """

    policy_hidden_size: int = 128
    policy_head_size: int = 128
    policy_head_layers: int = 2

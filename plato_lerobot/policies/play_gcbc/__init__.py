"""``play_gcbc``: Play-GCBC, goal-conditioned behaviour cloning on play windows (``configuration_play_gcbc.py``)."""

from plato_lerobot.policies.common.exports import lazy_exports
from plato_lerobot.policies.play_gcbc.configuration_play_gcbc import PlayGCBCConfig

__all__ = ["PlayGCBCConfig", "PlayGCBCPolicy", "make_play_gcbc_pre_post_processors"]

__getattr__ = lazy_exports(
    __name__,
    {
        "PlayGCBCPolicy": ".modeling_play_gcbc",
        "make_play_gcbc_pre_post_processors": ".processor_play_gcbc",
    },
)

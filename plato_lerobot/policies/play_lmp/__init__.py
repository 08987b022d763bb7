"""``play_lmp``: Play-LMP, latent plans over random play windows (``configuration_play_lmp.py``)."""

from plato_lerobot.policies.common.exports import lazy_exports
from plato_lerobot.policies.play_lmp.configuration_play_lmp import PlayLMPConfig

__all__ = ["PlayLMPConfig", "PlayLMPPolicy", "make_play_lmp_pre_post_processors"]

__getattr__ = lazy_exports(
    __name__,
    {
        "PlayLMPPolicy": ".modeling_play_lmp",
        "make_play_lmp_pre_post_processors": ".processor_play_lmp",
    },
)

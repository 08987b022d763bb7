"""``plato``, ``plato_pre`` and ``plato_r``: PLATO and its two ablations (``configuration_plato.py``)."""

from plato_lerobot.policies.common.exports import lazy_exports
from plato_lerobot.policies.plato.configuration_plato import PlatoConfig, PlatoPreConfig, PlatoRConfig

__all__ = [
    "PlatoConfig", "PlatoPreConfig", "PlatoRConfig", "PlatoPolicy", "PlatoPrePolicy", "PlatoRPolicy",
    "make_plato_pre_post_processors", "make_plato_pre_pre_post_processors", "make_plato_r_pre_post_processors",
]  # fmt: skip

__getattr__ = lazy_exports(
    __name__,
    {
        "PlatoPolicy": ".modeling_plato",
        "PlatoPrePolicy": ".modeling_plato",
        "PlatoRPolicy": ".modeling_plato",
        "make_plato_pre_post_processors": ".processor_plato",
        "make_plato_pre_pre_post_processors": ".processor_plato",
        "make_plato_r_pre_post_processors": ".processor_plato",
    },
)

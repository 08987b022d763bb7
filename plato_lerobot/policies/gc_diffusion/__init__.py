"""``gc_diffusion``: LeRobot's Diffusion Policy with the goal appended to the object state."""

from plato_lerobot.policies.common.exports import lazy_exports
from plato_lerobot.policies.gc_diffusion.configuration_gc_diffusion import GCDiffusionConfig

__all__ = ["GCDiffusionConfig", "GCDiffusionPolicy", "make_gc_diffusion_pre_post_processors"]

__getattr__ = lazy_exports(
    __name__,
    {
        "GCDiffusionPolicy": ".modeling_gc_diffusion",
        "make_gc_diffusion_pre_post_processors": ".processor_gc_diffusion",
    },
)

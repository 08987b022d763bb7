"""``gc_act``: LeRobot's ACT with the goal appended to the object state (see ``common/goal_conditioning.py``)."""

from plato_lerobot.policies.common.exports import lazy_exports
from plato_lerobot.policies.gc_act.configuration_gc_act import GCACTConfig

__all__ = ["GCACTConfig", "GCACTPolicy", "make_gc_act_pre_post_processors"]

__getattr__ = lazy_exports(
    __name__,
    {
        "GCACTPolicy": ".modeling_gc_act",
        "make_gc_act_pre_post_processors": ".processor_gc_act",
    },
)

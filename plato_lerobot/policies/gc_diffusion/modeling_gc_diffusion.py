"""``gc_diffusion``: LeRobot's ``DiffusionPolicy``, trained toward a goal (inside the object state)."""

# No postponed annotations here: LeRobot checks that __init__'s `config` annotation is the config class.
from lerobot.policies.diffusion.modeling_diffusion import DiffusionPolicy
from torch import Tensor

from plato_lerobot.policies.common.finite import require_finite_loss
from plato_lerobot.policies.common.goal_conditioning import GC_DIVERGED_FIX, GoalConditionedTraining
from plato_lerobot.policies.gc_diffusion.configuration_gc_diffusion import GCDiffusionConfig


class GCDiffusionPolicy(GoalConditionedTraining, DiffusionPolicy):
    """Diffusion Policy unchanged (observation / action queues, U-Net, diffusers' noise scheduler);
    the training batch gets its goal first."""

    config_class = GCDiffusionConfig
    name = "gc_diffusion"

    def __init__(self, config: GCDiffusionConfig, dataset_stats=None, dataset_meta=None, **kwargs):
        super().__init__(config)
        self.setup_goal_training(dataset_meta, dataset_stats)

    def forward(self, batch: dict[str, Tensor]) -> tuple[Tensor, None]:
        loss, info = super().forward(self.goal_conditioned_batch(batch))
        require_finite_loss(loss, info or {}, self.name, GC_DIVERGED_FIX)
        return loss, info

"""``gc_act``: LeRobot's ``ACTPolicy``, trained toward a goal (the goal arrives inside the object state)."""

# No postponed annotations here: LeRobot checks that __init__'s `config` annotation is the config class.
from lerobot.policies.act.modeling_act import ACTPolicy
from torch import Tensor

from plato_lerobot.policies.common.finite import require_finite_loss
from plato_lerobot.policies.common.goal_conditioning import GC_DIVERGED_FIX, GoalConditionedTraining
from plato_lerobot.policies.gc_act.configuration_gc_act import GCACTConfig


class GCACTPolicy(GoalConditionedTraining, ACTPolicy):
    """ACT unchanged (chunking, VAE, action queue); the training batch gets its goal and noise first."""

    config_class = GCACTConfig
    name = "gc_act"

    def __init__(self, config: GCACTConfig, dataset_stats=None, dataset_meta=None, **kwargs):
        super().__init__(config)
        self.setup_goal_training(dataset_meta, dataset_stats)

    def forward(self, batch: dict[str, Tensor]) -> tuple[Tensor, dict]:
        loss, info = super().forward(self.goal_conditioned_batch(batch))
        require_finite_loss(loss, info or {}, self.name, GC_DIVERGED_FIX)
        return loss, info

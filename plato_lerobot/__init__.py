"""plato-lerobot: PLATO (CoRL 2022), Play-LMP and Play-GCBC as LeRobot plugins, with play worlds.

Importing the package registers the gymnasium ids and the LeRobot env types (``plato_*``); it
is the only import side effect, and it stays light (no torch models, no physics engines).
"""

from plato_lerobot import worlds  # noqa: F401  (gymnasium ids)
from plato_lerobot.policies import configs as _policy_configs  # noqa: F401  (LeRobot policy types)
from plato_lerobot.worlds import lerobot_envs  # noqa: F401  (LeRobot env types)

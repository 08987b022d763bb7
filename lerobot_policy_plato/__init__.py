"""Entry point LeRobot's plugin discovery imports (distribution ``lerobot_policy_plato``).

Importing it registers PLATO's policies and the ``plato_*`` env types with LeRobot.
"""

import plato_lerobot  # noqa: F401

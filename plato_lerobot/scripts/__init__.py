"""The command-line entry points (``plato-*``), as LeRobot keeps its commands in ``scripts/lerobot_*.py``."""

"""Block3D-Flat: its env and tasks (``env.py``) and scripted primitives (``primitives.py``); its registry entry is in ``worlds/registry.py``."""

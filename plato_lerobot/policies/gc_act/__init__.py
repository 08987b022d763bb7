"""``gc_act``: LeRobot's ACT with the goal appended to the object state (see ``common/goal_conditioning.py``)."""

"""``gc_diffusion``: LeRobot's Diffusion Policy with the goal appended to the object state."""

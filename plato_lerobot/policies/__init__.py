"""PLATO, Play-LMP and Play-GCBC as LeRobot policies (``--policy.type=plato|play_lmp|play_gcbc``).

Importing :mod:`plato_lerobot.policies.configs` registers the config classes; LeRobot's factory
imports the ``modeling_*`` and ``processor_*`` modules lazily, by naming convention, so
importing the plugin never builds torch models.
"""

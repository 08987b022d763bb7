"""LeRobot-style exports of a policy package (``from plato_lerobot.policies.plato import PlatoPolicy``).

LeRobot's policy packages export their config, policy and processor factory. Ours export the same
names, but the policy and processor modules load on first use (PEP 562): LeRobot's plugin discovery
imports the configurations in every ``lerobot-*`` command, and that should not load the models.
"""

from __future__ import annotations

import importlib


def lazy_exports(package: str, modules: dict[str, str]):
    """A module-level ``__getattr__`` for ``package``: each name in ``modules`` from its (relative) module."""

    def __getattr__(name: str):  # noqa: N807  (the module-level hook Python looks up)
        if name in modules:
            return getattr(importlib.import_module(modules[name], package), name)
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    return __getattr__

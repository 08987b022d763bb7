"""A Python user of LeRobot's factories gets `plato` after plugin discovery (README, "Optional packages")."""

from __future__ import annotations

import subprocess
import sys

import pytest

UNKNOWN_BEFORE = """
from lerobot.policies.factory import get_policy_class
try:
    get_policy_class("plato")
except ValueError as error:
    print("unknown before:", "Unknown policy name 'plato'" in str(error))
"""
REGISTER = {
    "lerobot discovery": "from lerobot.utils.import_utils import register_third_party_plugins\nregister_third_party_plugins()",
    "plugin import": "import lerobot_policy_plato",
}


@pytest.mark.parametrize("how", sorted(REGISTER))
def test_get_policy_class_finds_plato_after_registration(how):
    """A fresh process, as a notebook starts: `import lerobot` alone does not know `plato`."""
    code = f"import lerobot\n{UNKNOWN_BEFORE}\n{REGISTER[how]}\nprint('after:', get_policy_class('plato').__name__)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "unknown before: True" in done.stdout and "after: PlatoPolicy" in done.stdout, (
        done.stdout + done.stderr[-2000:]
    )


EXPORTS = """
import importlib
import sys
import lerobot_policy_plato
lazy = [m for m in sys.modules if m.startswith("plato_lerobot.policies") and ".modeling_" in m]
print("modeling modules after import:", lazy)
from lerobot.policies.factory import get_policy_class
from lerobot.configs import PreTrainedConfig
for name in ("plato", "plato_pre", "plato_r", "play_lmp", "play_gcbc", "gc_act", "gc_diffusion"):
    policy, config = get_policy_class(name), PreTrainedConfig.get_choice_class(name)
    assert getattr(lerobot_policy_plato, policy.__name__) is policy, name
    assert getattr(lerobot_policy_plato, config.__name__) is config, name
    assert policy.__name__ in lerobot_policy_plato.__all__ and config.__name__ in lerobot_policy_plato.__all__
    package = importlib.import_module(policy.__module__.rsplit(".", 1)[0])  # the type's own package, as LeRobot's
    processors = importlib.import_module(policy.__module__.replace(".modeling_", ".processor_"))
    factory = f"make_{name}_pre_post_processors"
    assert getattr(package, policy.__name__) is policy and getattr(package, config.__name__) is config, name
    assert getattr(package, factory) is getattr(processors, factory), name
    assert {policy.__name__, config.__name__, factory} <= set(package.__all__), name
print("exports ok")
"""


def test_the_plugin_exports_every_policy_and_config_class_lazily():
    """`from lerobot_policy_plato import PlatoPolicy`, as from LeRobot's own packages; no model built at import."""
    done = subprocess.run([sys.executable, "-c", EXPORTS], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "modeling modules after import: []" in done.stdout and "exports ok" in done.stdout, done.stdout

"""Entry point LeRobot's plugin discovery imports (distribution ``lerobot_policy_plato``).

Importing it registers PLATO's policies and the ``plato_*`` env types with LeRobot, and exports
the policy and config classes, as LeRobot's own policy packages do::

    from lerobot_policy_plato import PlatoConfig, PlatoPolicy

The policy classes are imported on first use (PEP 562), so LeRobot's discovery, which imports
this module in every ``lerobot-*`` command, builds no torch models.

It also replaces LeRobot's ~100-line torchcodec traceback (logged each time a dataset is opened
when the system FFmpeg libraries are missing) by one line, in LeRobot's own commands too
(``plato_lerobot/datasets/ffmpeg.py``; README.md, "FFmpeg"), and, when a LeRobot command fails on
a damaged parquet file, names the file and the fix after LeRobot's traceback
(``plato_lerobot/datasets/integrity.py``). Started by ``plato-benchmark``, a LeRobot command stops when
the benchmark dies (``plato_lerobot/lifetime.py``).
"""

import plato_lerobot  # noqa: F401  (registers the policy and env types)
from plato_lerobot.datasets.ffmpeg import shorten_missing_ffmpeg
from plato_lerobot.datasets.integrity import explain_unreadable_data_at_exit
from plato_lerobot.lifetime import follow_parent_from_env
from plato_lerobot.policies.common.exports import lazy_exports
from plato_lerobot.policies.gc_act.configuration_gc_act import GCACTConfig
from plato_lerobot.policies.gc_diffusion.configuration_gc_diffusion import GCDiffusionConfig
from plato_lerobot.policies.plato.configuration_plato import PlatoConfig, PlatoPreConfig, PlatoRConfig
from plato_lerobot.policies.play_gcbc.configuration_play_gcbc import PlayGCBCConfig
from plato_lerobot.policies.play_lmp.configuration_play_lmp import PlayLMPConfig

shorten_missing_ffmpeg()
explain_unreadable_data_at_exit()
follow_parent_from_env()

_POLICIES = {
    "PlatoPolicy": "plato_lerobot.policies.plato.modeling_plato",
    "PlatoPrePolicy": "plato_lerobot.policies.plato.modeling_plato",
    "PlatoRPolicy": "plato_lerobot.policies.plato.modeling_plato",
    "PlayLMPPolicy": "plato_lerobot.policies.play_lmp.modeling_play_lmp",
    "PlayGCBCPolicy": "plato_lerobot.policies.play_gcbc.modeling_play_gcbc",
    "GCACTPolicy": "plato_lerobot.policies.gc_act.modeling_gc_act",
    "GCDiffusionPolicy": "plato_lerobot.policies.gc_diffusion.modeling_gc_diffusion",
}

__all__ = [
    "PlatoConfig",
    "PlatoPreConfig",
    "PlatoRConfig",
    "PlayLMPConfig",
    "PlayGCBCConfig",
    "GCACTConfig",
    "GCDiffusionConfig",
    *_POLICIES,
]

__getattr__ = lazy_exports(__name__, _POLICIES)

"""``plato-benchmark``: the paper's comparison as one command.

For a world: record scripted play (``plato-record``), segment it (``plato-segment``), train every
method for every seed (``lerobot-train``), evaluate all tasks in one ``lerobot-eval`` call per run,
and write ``results.md`` / ``results.csv`` / ``results.json``, a grouped bar chart and a t-SNE of
posterior latents. See :mod:`plato_lerobot.scripts.plato_benchmark`.
"""

from plato_lerobot.benchmark.presets import PRESETS, Preset

__all__ = ["PRESETS", "Preset"]

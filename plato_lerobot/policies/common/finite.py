"""A non-finite training loss stops ``lerobot-train`` before the optimiser applies it.

LeRobot's loop steps on whatever ``forward`` returns, logs ``loss:nan`` and saves the NaN weights
as a checkpoint with exit code 0. Raising from ``forward`` instead leaves every checkpoint saved
so far intact and ends the run with a message that names the loss terms and what to try.
"""

from __future__ import annotations

import math

from torch import Tensor


class NonFiniteLossError(FloatingPointError):
    """The training loss is NaN or inf; the message names its terms and the fix."""


def require_finite_loss(loss: Tensor, info: dict, policy: str, fix: str) -> None:
    value = float(loss.detach().float().mean())
    if math.isfinite(value):
        return
    terms = ", ".join(
        f"{k} {float(v):.4g}"
        for k, v in info.items()
        if isinstance(v, (int, float, Tensor)) and getattr(v, "numel", lambda: 1)() == 1
    )
    raise NonFiniteLossError(
        f"{policy}: the training loss is {value} ({terms or 'no terms logged'}); training stops before the optimiser "
        f"applies it, so no NaN checkpoint is written (the checkpoints saved so far are intact). {fix}"
    )

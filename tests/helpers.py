"""The one way the tests run a command as a user does: a subprocess with the test environment.

conftest.py puts every cache in a temporary folder and sets HF_HUB_OFFLINE and one BLAS thread in
``os.environ``, so every command here inherits them.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

BIN = Path(sys.executable).parent  # the environment's console scripts: plato-*, lerobot-*
REPO = Path(__file__).resolve().parents[1]


def run(args: list[str], ok: bool = True, timeout: int = 600, env: dict | None = None, cwd: Path = REPO) -> str:
    """Run ``args`` (a bare first word is a console script of this environment); its stdout and stderr.

    Fails the test, with the output's tail, when the exit status is not what ``ok`` expects.
    """
    program = str(BIN / args[0]) if "/" not in str(args[0]) and (BIN / args[0]).exists() else str(args[0])
    done = subprocess.run(
        [program, *map(str, args[1:])],
        capture_output=True,
        text=True,
        timeout=timeout,
        env={**os.environ, **(env or {})},
        cwd=cwd,
    )
    output = done.stdout + done.stderr
    assert (done.returncode == 0) == ok, f"{args[0]} exited {done.returncode}:\n{output[-6000:]}"
    return output

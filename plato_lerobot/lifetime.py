"""Child processes that end with their parent: no orphan keeps recording, training or evaluating.

A parent killed outright (SIGKILL, the OOM killer) cannot stop its children, and a ``plato-record``
worker or a benchmark's ``lerobot-eval`` would run on for minutes as an orphan. Linux delivers a
signal to a process whose parent dies if the process asks for it (``prctl(PR_SET_PDEATHSIG)``);
elsewhere a thread polls the parent's pid once a second.

``plato-benchmark`` starts its commands with ``PLATO_STOP_WITH_PARENT=<its pid>``; the commands it
starts call :func:`follow_parent_from_env` (LeRobot's through the ``lerobot_policy_plato`` plugin
module, which every ``lerobot-*`` command imports; ours in their ``main``).
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time

PARENT_ENV = "PLATO_STOP_WITH_PARENT"


def stop_with_parent(parent_pid: int) -> None:
    """Have this process receive SIGTERM (a clean stop, as Ctrl-C) when ``parent_pid``, its parent, dies."""
    if sys.platform.startswith("linux"):
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # 1 = PR_SET_PDEATHSIG
    else:

        def poll() -> None:
            while os.getppid() == parent_pid:
                time.sleep(1.0)
            os.kill(os.getpid(), signal.SIGTERM)

        threading.Thread(target=poll, daemon=True).start()
    if os.getppid() != parent_pid:  # it died before the line above
        os.kill(os.getpid(), signal.SIGTERM)


def follow_parent_from_env() -> None:
    """:func:`stop_with_parent` for the pid in ``PLATO_STOP_WITH_PARENT``, if this process's parent is that pid.

    The variable is inherited by grandchildren too; only a direct child of the pid follows it. A
    process whose parent died while it was still starting (before this runs) stops at once.
    """
    value = os.environ.get(PARENT_ENV, "")
    if not value.isdigit():
        return
    if os.getppid() == int(value):
        stop_with_parent(int(value))
    elif not pid_alive(int(value)):
        os.kill(os.getpid(), signal.SIGTERM)  # orphaned before it could ask


def pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True

"""``plato-inspect``: check a downloaded checkpoint without loading it.

    plato-inspect CHECKPOINT [--world block2d]

CHECKPOINT is a ``pretrained_model`` folder or a Hub id (its JSON and safetensors files are fetched,
nothing is instantiated). Checks the processor steps (only steps registered with LeRobot's
processor registry: a checkpoint can otherwise name any class for LeRobot to run on load), the
safetensors headers and sizes, ``config.json`` and its policy type, and, with ``--world``, that the
checkpoint was trained on that world's play. Exit code 0 when it is safe to load, 1 otherwise.
Run it before ``lerobot-eval --policy.path=...`` on a checkpoint you did not train (docs/security.md).
"""

from __future__ import annotations

import argparse
import sys

from plato_lerobot.policies.common.checkpoint_check import inspect_checkpoint
from plato_lerobot.worlds.registry import WORLDS


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="plato-inspect", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("checkpoint", help="a pretrained_model folder or a Hub id (user/name)")
    parser.add_argument("--world", choices=sorted(WORLDS), help="also check it was trained on this world's play")
    args = parser.parse_args(argv)
    report = inspect_checkpoint(args.checkpoint, args.world)
    print(report.describe())
    sys.exit(0 if report.ok else 1)


if __name__ == "__main__":
    main()

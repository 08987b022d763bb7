"""plato-segment's pre-flight checks: each returns the one line that names the problem and its fix, or None."""

from __future__ import annotations

import json
from pathlib import Path

from huggingface_hub import constants as hub_constants
from lerobot.utils.constants import HF_LEROBOT_HOME

from plato_lerobot.datasets.integrity import readable_problem


def input_problem(input_dir: Path | None, repo_id: str) -> str | None:
    """Why the input cannot be read, checked on disk before LeRobot is asked, or None.

    LeRobot treats a folder it cannot read as a Hub dataset to download, so a mistyped path
    otherwise ends in an ``OfflineModeIsEnabled`` / "repository not found" error that never
    names the folder. A Hub id (no ``--input``) is checked only where it must be read locally:
    a cached copy, or offline.
    """
    if input_dir is not None:
        return dataset_problem(input_dir, repo_id, "--input")
    cached = HF_LEROBOT_HOME / repo_id
    if cached.exists():
        return dataset_problem(cached, repo_id, f"--input-repo-id {repo_id} (cached at {cached})")
    if hub_constants.HF_HUB_OFFLINE:
        return (
            f"--input-repo-id {repo_id}: no local copy at {cached} and the Hub is offline (HF_HUB_OFFLINE=1); "
            "pass --input DIR for a dataset on disk, or unset HF_HUB_OFFLINE to download it"
        )
    return None


def dataset_problem(root: Path, repo_id: str, label: str) -> str | None:
    """What is missing for ``root`` to be a segmentable LeRobotDataset, or None.

    Besides ``meta/info.json`` (a dataset at all) and at least one episode, the input needs
    ``meta/stats.json``: the output copies those statistics and only adds the new columns', so
    without them it would silently lack the normalisation stats every policy trains with. Last,
    every parquet footer must read (``integrity.readable_problem``: the unreadable file and the fix).
    """
    if not root.exists():
        return f"{label} {root} does not exist; give the folder plato-record wrote (the one holding meta/info.json)"
    if not root.is_dir():
        return f"{label} {root} is a file; give the dataset folder (the one holding meta/info.json)"
    info = root / "meta" / "info.json"
    if not info.is_file():
        inner = sorted(str(path.parent.parent) for path in root.glob("*/meta/info.json"))
        hint = (
            f"; did you mean {inner[0]}?"
            if inner
            else "; record one with plato-record, or point at the folder holding meta/"
        )
        return f"{label} {root} is not a LeRobotDataset: it has no meta/info.json{hint}"
    try:
        episodes = json.loads(info.read_text())["total_episodes"]
    except (ValueError, KeyError, TypeError) as error:
        return f"{label} {root}: meta/info.json is not a LeRobot dataset description ({error!r})"
    if episodes == 0:
        return f"{label} {root} holds no episodes (meta/info.json says total_episodes 0): nothing to segment"
    if not (root / "meta" / "stats.json").is_file():
        return missing_stats_message(root, repo_id, label)
    unreadable = readable_problem(root)  # LeRobot would say DatasetGenerationError, naming no file
    if unreadable:
        return f"{label} {unreadable}"
    return None


def missing_stats_message(root: Path, repo_id: str, label: str) -> str:
    """The refusal for a dataset without statistics, naming LeRobot's own way to compute them."""
    return (
        f"{label} {root} has no meta/stats.json (the statistics the output copies and policies normalise with). "
        f"Compute them with LeRobot: lerobot-edit-dataset --repo_id {repo_id} --root {root} --new_root {root} "
        "--operation.type recompute_stats --operation.overwrite true "
        "(or lerobot.datasets.recompute_stats in Python), then rerun plato-segment"
    )


def separation_problem(input_root: Path, output: Path) -> str | None:
    """Why ``output`` may not be written next to ``input_root``, or None.

    Writing the output replaces it as a whole (``--overwrite``) and LeRobot copies the input
    file by file into it, so an output equal to, inside or around the input would delete or
    recurse into the data being read. Symlinks are resolved, so no alias slips through.
    """
    source, target = input_root.resolve(), output.resolve()
    if source == target:
        return f"--output {target} is the input dataset: the input is never modified; choose another --output"
    if target.is_relative_to(source):
        return f"--output {target} lies inside the input dataset {source}; choose an --output outside it"
    if source.is_relative_to(target):
        return (
            f"the input dataset {source} lies inside --output {target}, which plato-segment would replace; "
            "choose an --output that does not contain the input"
        )
    return None


def output_problem(output: Path, overwrite: bool) -> str | None:
    """Why ``output`` cannot be written (with or without ``--overwrite``), or None.

    ``--overwrite`` deletes the folder, so it is only honoured for what plato-segment could
    have written itself: a LeRobotDataset (``meta/info.json``) or an empty folder. Anything
    else is named, so a mistyped ``--output`` never costs unrelated files.
    """
    if not output.exists():
        return None
    if not output.is_dir():
        return f"--output {output} is a file, not a dataset folder; choose another --output"
    is_dataset = (output / "meta" / "info.json").is_file()
    entries = sorted(entry.name for entry in output.iterdir())
    if is_dataset or not entries:
        if overwrite:
            return None
        kind = "a LeRobotDataset" if is_dataset else "an empty folder"
        return f"{output} exists ({kind}); pass --overwrite to replace it"
    shown = ", ".join(entries[:5]) + (f", ... ({len(entries)} entries)" if len(entries) > 5 else "")
    return (
        f"--output {output} exists and is not a LeRobotDataset (no meta/info.json); it holds: {shown}. "
        "plato-segment only replaces a dataset or an empty folder, even with --overwrite: "
        "choose another --output, or move those files away yourself"
    )

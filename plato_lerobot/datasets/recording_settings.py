"""What a recording is: the settings ``plato-record`` started it with, kept for ``--resume``.

A resume appends to the dataset, so it must play the same kind of data: the same world and world
options, the same source (scripted play, keyboard play or goal demos), the same action labels and
primitive kind weights, and the same rate. Otherwise phase-label, carrot and goal-demo episodes end up in one dataset under
one card. The settings are kept in ``meta/plato_recording.json`` (LeRobot ignores the file), written
with the episode ids at every close, so a killed recording has them too.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

SETTINGS_FILE = Path("meta") / "plato_recording.json"
# setting -> the plato-record flag that sets it (for the refusal)
FLAGS = {
    "world": "--world",
    "source": "--source",
    "action_labels": "--action-labels",
    "kind_weights": "--kind-weights",
    "yaw_range": "--yaw-range",
    "video": "--video",
    "fps": "the world's rate (fps)",
}


class RecordingSettingsError(ValueError):
    """A resume with settings other than the recording's."""


def recording_settings(
    world: str,
    source: str,
    action_labels: str | None,
    yaw_range: str | None,
    video: bool,
    fps: int,
    kind_weights: dict[str, float] | None = None,
) -> dict:
    return {
        "world": world,
        "source": source,
        "action_labels": action_labels,
        "yaw_range": yaw_range,
        "video": bool(video),
        "fps": int(fps),
        "kind_weights": dict(kind_weights or {}),  # {}: the kinds drawn uniformly
    }


def write_settings(root: Path, settings: dict) -> None:
    """Replace the settings file in one step (a kill while writing leaves the old one)."""
    temporary = root / SETTINGS_FILE.with_suffix(".tmp")
    temporary.write_text(json.dumps(settings, indent=2))
    os.replace(temporary, root / SETTINGS_FILE)


def read_settings(root: Path) -> dict | None:
    path = Path(root) / SETTINGS_FILE
    return json.loads(path.read_text()) if path.exists() else None


def differences(recorded: dict, now: dict) -> list[str]:
    """One line per setting that differs, naming its flag and both values."""
    return [
        f"{FLAGS.get(key, key)}: recorded {recorded.get(key)!r}, now {now.get(key)!r}"
        for key in now
        if key in recorded and recorded[key] != now[key]
    ]


def check_resume(root: Path, now: dict) -> str | None:
    """Refuse a resume whose settings differ from the recording's; a note when they cannot all be checked.

    Recordings made before the settings file existed still carry their world (``robot_type``) and
    rate in ``meta/info.json``; those two are checked, the rest cannot be.
    """
    recorded = read_settings(root)
    note = None
    if recorded is not None:
        recorded = {"kind_weights": {}, **recorded}  # settings files from before the option: uniform kinds
    else:
        info = json.loads((Path(root) / "meta" / "info.json").read_text())
        recorded = {"world": info.get("robot_type"), "fps": info.get("fps")}
        note = (
            f"{root} has no {SETTINGS_FILE} (recorded before it existed): only its world and fps are checked; "
            f"make sure --source / --action-labels / --yaw-range are the ones it was recorded with."
        )
    if lines := differences(recorded, now):
        raise RecordingSettingsError(
            f"Cannot resume {root} with other settings than it was recorded with:\n  "
            + "\n  ".join(lines)
            + "\nRerun with the recorded settings, or record into a new --root (merge datasets afterwards with "
            "`lerobot-edit-dataset --operation.type merge` if you want them together)."
        )
    return note

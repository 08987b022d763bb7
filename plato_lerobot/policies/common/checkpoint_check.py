"""Check a checkpoint before anything in it is instantiated.

LeRobot's processor loader (``PolicyProcessorPipeline.from_pretrained``) builds every step a
checkpoint's ``policy_preprocessor.json`` / ``policy_postprocessor.json`` names: a step given as
``{"class": "any.module.Class", "config": {...}}`` is imported and called with that config, so a
downloaded checkpoint can run any program (``subprocess.Popen`` included) when it is loaded. This
module reads the checkpoint's files as data only (JSON, the safetensors header) and says what is
wrong, before our entry points (``plato-diagnose``, ``plato-benchmark``'s t-SNE, the example
script and notebook) hand it to LeRobot:

- every processor step is one registered with LeRobot's ``ProcessorStepRegistry`` (LeRobot's own
  steps and ours), named by ``registry_name``, or by ``class`` only when that is a registered
  step's own class; a ``state_file`` is a plain file of the checkpoint folder;
- every ``*.safetensors`` file has a readable header whose tensors fill the file exactly (a
  truncated download otherwise fails with "incomplete metadata", naming no file);
- ``config.json`` is JSON with a ``type`` LeRobot knows (a half-written one otherwise fails as
  "Couldn't instantiate class EvalPipelineConfig");
- optionally, the trained feature layout is a given world's.

``plato-inspect CHECKPOINT`` prints the same report (docs/security.md).
"""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass, field
from pathlib import Path

from plato_lerobot.features import ACTION

PROCESSOR_FILES = ("policy_preprocessor.json", "policy_postprocessor.json")
SAFETENSORS_DTYPE_BYTES = {
    "F64": 8,
    "F32": 4,
    "F16": 2,
    "BF16": 2,
    "I64": 8,
    "I32": 4,
    "I16": 2,
    "I8": 1,
    "U8": 1,
    "BOOL": 1,
    "F8_E4M3": 1,
    "F8_E5M2": 1,
    "U16": 2,
    "U32": 4,
    "U64": 8,
}


class UnsafeCheckpointError(ValueError):
    """A checkpoint names code to run, or its files are damaged; the message lists every problem."""


@dataclass
class CheckpointReport:
    root: Path
    policy_type: str | None = None
    steps: list[str] = field(default_factory=list)  # "file: registry name" per processor step
    tensors: dict[str, int] = field(default_factory=dict)  # safetensors file -> tensor count
    worlds: list[str] = field(default_factory=list)  # the worlds whose feature layout the checkpoint has
    problems: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.problems

    @property
    def world(self) -> str | None:
        """The first world with the checkpoint's layout (Block3D-Flat, Block3D-Platforms and Mug3D-Platforms share one)."""
        return self.worlds[0] if self.worlds else None

    def describe(self) -> str:
        lines = [
            f"checkpoint {self.root}",
            f"  policy type: {self.policy_type or '?'}",
            f"  trained on: {' / '.join(self.worlds) + ' play' if self.worlds else 'no known world layout'}",
        ]
        lines += [f"  processor step: {step}" for step in self.steps]
        lines += [f"  {name}: {count} tensors, header and size consistent" for name, count in self.tensors.items()]
        lines += [f"  PROBLEM: {problem}" for problem in self.problems]
        lines.append(
            "  verdict: "
            + (
                "safe to load (no code named, files intact)"
                if self.ok
                else f"do not load it: {len(self.problems)} problem(s)"
            )
        )
        return "\n".join(lines)


def registered_steps() -> dict[str, str]:
    """LeRobot's processor registry (after our plugin registered its steps): name -> 'module.Class'."""
    import lerobot.processor  # noqa: F401  (registers LeRobot's steps)
    from lerobot.processor.pipeline import ProcessorStepRegistry

    import lerobot_policy_plato  # noqa: F401  (registers the policy types)
    import plato_lerobot.policies.common.goal_conditioning  # noqa: F401  (registers our goal step)

    return {
        name: f"{cls.__module__}.{cls.__qualname__}"
        for name in ProcessorStepRegistry.list()
        if (cls := ProcessorStepRegistry.get(name)) is not None
    }


def check_processors(root: Path, report: CheckpointReport) -> None:
    registry = registered_steps()
    classes = set(registry.values())
    for name in PROCESSOR_FILES:
        path = root / name
        if not path.is_file():
            report.problems.append(f"{name} is missing (LeRobot's evaluation needs it)")
            continue
        try:
            steps = json.loads(path.read_text())["steps"]
        except (ValueError, KeyError, TypeError) as error:
            report.problems.append(f"{name} is not a processor pipeline ({error!r})")
            continue
        for index, step in enumerate(steps if isinstance(steps, list) else [steps]):
            where = f"{name} step {index}"
            if not isinstance(step, dict):
                report.problems.append(f"{where} is not a step description: {step!r}")
                continue
            by_name = "registry_name" in step
            named = step.get("registry_name", step.get("class"))
            if named is None:
                report.problems.append(f"{where} names no registry_name or class")
            elif named in (registry if by_name else classes):
                report.steps.append(f"{name}: {named}")
            elif by_name:
                report.problems.append(
                    f"{where} names {named!r}, which no installed LeRobot or PLATO processor step registers"
                )
            else:
                report.problems.append(
                    f"{where} would import and run {named!r}, which is not a registered processor "
                    "step (LeRobot would instantiate it on load)"
                )
            state = step.get("state_file")
            if state is not None and (Path(state).name != state or not (root / state).is_file()):
                report.problems.append(f"{where}'s state_file {state!r} is not a file of the checkpoint folder")


def safetensors_problem(path: Path) -> tuple[int, str | None]:
    """(tensor count, problem): the header reads and its tensors fill the file exactly."""
    size = path.stat().st_size
    with open(path, "rb") as handle:
        start = handle.read(8)
        if len(start) < 8:
            return 0, f"{path.name} is {size} bytes, too short for a safetensors file (cut short?)"
        (header_len,) = struct.unpack("<Q", start)
        if header_len > size - 8:
            return 0, f"{path.name}: its header says {header_len} bytes but the file has {size} (cut short?)"
        try:
            header = json.loads(handle.read(header_len))
        except ValueError:
            return 0, f"{path.name}: its header is not JSON (damaged)"
    tensors = {k: v for k, v in header.items() if k != "__metadata__"}
    end = 0
    for name, info in tensors.items():
        try:
            lo, hi = info["data_offsets"]
            count = 1
            for dim in info["shape"]:
                count *= int(dim)
            width = SAFETENSORS_DTYPE_BYTES[info["dtype"]]
        except (KeyError, TypeError, ValueError):
            return len(tensors), f"{path.name}: tensor {name!r} has a malformed entry {info!r}"
        if hi - lo != count * width:
            return len(tensors), f"{path.name}: tensor {name!r} spans {hi - lo} bytes for {count} x {width}"
        end = max(end, hi)
    if 8 + header_len + end != size:
        return len(tensors), (
            f"{path.name} has {size} bytes but its tensors end at byte {8 + header_len + end} "
            "(a truncated download or copy: fetch it again)"
        )
    return len(tensors), None


def check_config(root: Path, report: CheckpointReport, world: str | None) -> None:
    from lerobot.configs.policies import PreTrainedConfig

    from plato_lerobot.policies.common.world_layout import known_layouts

    path = root / "config.json"
    try:
        config = json.loads(path.read_text())
    except FileNotFoundError:
        report.problems.append("config.json is missing")
        return
    except ValueError as error:
        report.problems.append(f"config.json is not JSON ({error}; half-written or cut short: fetch it again)")
        return
    report.policy_type = config.get("type")
    if report.policy_type not in PreTrainedConfig.get_known_choices():
        report.problems.append(
            f"config.json has policy type {report.policy_type!r}, which no installed LeRobot policy registers"
        )
    report.worlds = [layout.world for layout in known_layouts() if has_layout(config, layout)]
    if world is not None and world not in report.worlds:
        trained = f"{report.world} play" if report.world else "a layout no PLATO world has"
        report.problems.append(
            f"trained on {trained}, not on {world} play"
            + (f": evaluate it with --env.type=plato_{report.world}" if report.world else "")
        )


def has_layout(config: dict, layout) -> bool:
    """Whether a checkpoint's config was trained on ``layout``'s play: its feature names where training
    saved them (our play methods), else its feature widths (LeRobot's ACT and Diffusion Policy)."""
    if config.get("robot_names") and config.get("object_names"):
        return (tuple(config["robot_names"]), tuple(config["object_names"])) == (
            layout.robot_names,
            layout.object_names,
        )
    features = {**config.get("input_features", {}), **config.get("output_features", {})}
    widths = {key: (features.get(key) or {}).get("shape", [None])[0] for key in (*layout.widths, ACTION)}
    return widths == {**layout.widths, ACTION: len(layout.action_names)}


def inspect_checkpoint(checkpoint: str | Path, world: str | None = None) -> CheckpointReport:
    """Read a checkpoint folder (or a Hub id, fetched without being loaded) as data; report every problem."""
    root = local_folder(checkpoint)
    report = CheckpointReport(root)
    if not root.is_dir():
        report.problems.append(f"{root} is not a folder")
        return report
    check_config(root, report, world)
    check_processors(root, report)
    for path in sorted(root.glob("*.safetensors")):
        count, problem = safetensors_problem(path)
        if problem:
            report.problems.append(problem)
        else:
            report.tensors[path.name] = count
    if not (root / "model.safetensors").is_file():
        report.problems.append("model.safetensors is missing")
    return report


def local_folder(checkpoint: str | Path) -> Path:
    """A local folder as given; a Hub id's files (JSON and safetensors only) from the Hub cache or the Hub."""
    path = Path(checkpoint)
    if path.exists() or str(checkpoint).startswith((".", "/")) or str(checkpoint).count("/") != 1:
        return path
    from huggingface_hub import snapshot_download

    return Path(snapshot_download(str(checkpoint), allow_patterns=["*.json", "*.safetensors", "*.md"]))


def require_safe_checkpoint(checkpoint: str | Path, world: str | None = None) -> Path:
    """The checkpoint's local folder, or :class:`UnsafeCheckpointError` listing every problem."""
    report = inspect_checkpoint(checkpoint, world)
    if not report.ok:
        raise UnsafeCheckpointError(
            f"refusing to load {checkpoint}: " + "; ".join(report.problems) + f". Details: plato-inspect {checkpoint}"
        )
    return report.root

"""The run matrix: the real ``plato-record`` / ``plato-segment`` / ``lerobot-train`` / ``lerobot-eval``
commands as subprocesses, one folder per stage, each finished stage kept (resumable).

Layout under ``--output``::

    data/play, data/play_segmented            training play (+ ``*.done.json`` markers; segmented by contact
                                              or, with ``--segmentation motion``, without it)
    data/heldout, data/heldout_segmented      held-out play (another seed) for the latent t-SNE
    runs/<method>/seed<k>/train               lerobot-train output_dir (checkpoints/last/pretrained_model)
    runs/<method>/seed<k>/train.done.json     training wall time, samples/s, steps, batch
    runs/<method>/seed<k>/eval                lerobot-eval output_dir (eval_info.json, videos)
    runs/<method>/seed<k>/eval.done.json      per-task success parsed from eval_info.json ``per_group``
    logs/*.log                                every command's full output

A rerun skips every stage whose ``.done.json`` exists; an interrupted training resumes from its
last checkpoint with ``lerobot-train --config_path=.../train_config.json --resume=true``. Each
stage's ``.done.json`` (and an unfinished training's ``train.settings.json``) holds the settings
that made it (:meth:`Benchmark.stage_settings`); a rerun with other settings refuses, naming each
difference, unless ``--redo`` names the stage kind, so a folder never mixes budgets under one label.
Every command runs with ``PLATO_STOP_WITH_PARENT`` (it stops when the benchmark dies), and Ctrl-C or
SIGTERM stops the running ones (:func:`stop_children`): finished stages stay, a rerun resumes.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from dataclasses import asdict, dataclass
from importlib.resources.abc import Traversable
from pathlib import Path

from plato_lerobot.benchmark.presets import PLAY_METHODS, Preset
from plato_lerobot.datasets.record import SHARDS_DIR
from plato_lerobot.policies.common.config import split_test_time
from plato_lerobot.worlds.registry import WORLDS

BIN = Path(sys.executable).parent
LOG_LINE = re.compile(r"step:\S+ .*?updt_s:(?P<updt>[\d.]+) data_s:(?P<data>[\d.]+)")
# Our policies log ``l1`` (one action per frame); ACT logs ``l1_loss`` over its whole chunk. Both are
# L1 of normalised actions; Diffusion Policy logs only its denoising loss, so it has no L1.
L1_LINE = re.compile(r"step:\S+ .*? l1(?:_loss)?:(?P<l1>[\d.]+)")
PROGRESS = re.compile(r"(\d+)/(\d+) \[")


class StageFailedError(RuntimeError):
    pass


class Interrupted(StageFailedError):  # noqa: N818  (a stop, not an error)
    """Ctrl-C or SIGTERM stopped the benchmark; finished stages are kept."""


class StageSettingsError(RuntimeError):
    """A finished stage was made with other settings than this run asks for."""


STAGE_KINDS = ("train", "eval", "diagnose")
_LIVE: set[subprocess.Popen] = set()  # the commands running now, for stop_children
_LIVE_LOCK = threading.Lock()
_STOP = threading.Event()


def stop_children(signum: int = signal.SIGTERM) -> None:
    """Stop every running command (SIGTERM) and start no new one: Ctrl-C / SIGTERM of the benchmark."""
    _STOP.set()
    with _LIVE_LOCK:
        for process in _LIVE:
            if process.poll() is None:
                process.send_signal(signal.SIGTERM)


SEGMENTED_BEFORE = {"segmentation": "contact", "false_contact": 0.0}  # what a segmentation without these keys used
RECORDED_BEFORE = {"kind_weights": {}}  # what a recording without these keys used


def upgraded(made: dict) -> dict:
    """Stored settings in today's layout. Stages made before test-time flags were kept apart held
    them among the training's ``policy_flags``: such a training still matches, and such an
    evaluation or diagnosis acted with them."""
    made = dict(made)
    if isinstance(made.get("train"), dict):
        made.setdefault("test_time_flags", split_test_time(made["train"].get("policy_flags", []))[1])
        made["train"] = upgraded(made["train"])
    if "policy_flags" in made:
        made["policy_flags"] = split_test_time(made["policy_flags"])[0]
    return made


def acting_flags(test_time_flags: list[str], eval_flags: tuple[str, ...]) -> tuple[str, ...]:
    """What ``lerobot-eval`` gets: the method's test-time periods (its config's, which a checkpoint
    trained before they changed does not hold), then ``eval_flags``, which override them."""
    overridden = {flag.split("=", 1)[0] for flag in eval_flags}
    return (*(f for f in test_time_flags if f.split("=", 1)[0] not in overridden), *eval_flags)


def setting_differences(made: dict, wanted: dict) -> list[str]:
    made = upgraded(made)
    return [
        f"{key} {made.get(key)!r} (this run: {wanted[key]!r})"
        for key in wanted
        if key in made and made[key] != wanted[key]
    ]


def command_path(name: str) -> str:
    local = BIN / name
    if local.exists():
        return str(local)
    found = shutil.which(name)
    if not found:
        raise FileNotFoundError(f"command {name!r} not found next to {sys.executable} nor on PATH")
    return found


def child_env() -> dict:
    from plato_lerobot.lifetime import PARENT_ENV

    env = dict(os.environ)
    env[PARENT_ENV] = str(os.getpid())  # the command stops when the benchmark dies (plato_lerobot/lifetime.py)
    env.setdefault("OMP_NUM_THREADS", "1")
    env.setdefault("HF_HUB_OFFLINE", "1")
    env.setdefault("TOKENIZERS_PARALLELISM", "false")
    return env


def read_json(path: Path | Traversable):
    return json.loads(path.read_text()) if path.is_file() else None


def write_json(path: Path, value) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(value, indent=2))
    tmp.replace(path)


def policy_overrides(world: str, method: str, device: str) -> list[str]:
    """``--policy.<field>=<value>`` for the world's config (configs/<world>/<method>.json), if any."""
    config = read_json(WORLDS[world].config(method))
    if not config:
        return []
    flags = []
    for key, value in config.get("policy", {}).items():
        if key in ("type", "device", "push_to_hub", "repo_id"):
            continue
        if isinstance(value, bool):
            value = str(value).lower()
        elif isinstance(value, (list, dict)):
            continue
        flags.append(f"--policy.{key}={value}")
    return flags


def recipe_flags(world: str, method: str, preset: Preset) -> list[str]:
    """The world's config for ``method`` with the preset's learning rate, as ``--policy.*`` flags.

    The preset's learning rate and windows per frame are tuned for the play methods; ACT and
    Diffusion Policy (gc_*) keep their own (LeRobot's loader delivers their chunks).
    """
    flags = policy_overrides(world, method, preset.device)
    if method not in PLAY_METHODS:
        return flags
    if preset.optimizer_lr is not None:
        flags = [f for f in flags if not f.startswith("--policy.optimizer_lr=")]
        flags.append(f"--policy.optimizer_lr={preset.optimizer_lr}")
    if preset.windows_per_frame > 1:
        flags.append(f"--policy.windows_per_frame={preset.windows_per_frame}")
    return flags


def trained_windows_per_frame(model: Path) -> int:
    """Training samples per loaded frame of a trained checkpoint (``windows_per_frame`` in its config.json;
    1 for a type without the field), so samples = steps x batch x this, whatever flags set it."""
    return int((read_json(model / "config.json") or {}).get("windows_per_frame", 1))


def config_budget(world: str, method: str) -> tuple[int, int]:
    """(steps, batch_size) of the world's config for a method (the paper's scale)."""
    config = read_json(WORLDS[world].config(method)) or {}
    return int(config.get("steps", 100_000)), int(config.get("batch_size", 1024))


@dataclass
class RunKey:
    """One training run. A named ``variant`` (``benchmarks/noise_study.py``'s training noise) trains
    the method with ``extra_flags`` added, in its own folder ``runs/<method>+<variant>``."""

    method: str
    seed: int
    variant: str = ""
    extra_flags: tuple[str, ...] = ()

    @property
    def folder(self) -> str:
        return f"{self.method}+{self.variant}" if self.variant else self.method

    @property
    def name(self) -> str:
        return f"{self.folder}/seed{self.seed}"


class Benchmark:
    """One world x preset in one output folder."""

    def __init__(self, output: Path, world: str, preset: Preset, quiet: bool = False, redo: tuple[str, ...] = ()):
        if world not in WORLDS:
            raise ValueError(f"unknown world {world!r}; the benchmark knows {sorted(WORLDS)}")
        self.out, self.world, self.preset, self.quiet = Path(output), world, preset, quiet
        # A retrained run's evaluation and diagnosis are redone with it (their settings name the training's).
        self.redo = set(STAGE_KINDS) if "train" in redo else set(redo)
        self.env_type = WORLDS[world].env_type
        (self.out / "logs").mkdir(parents=True, exist_ok=True)
        self._print_lock = threading.Lock()
        self.single_task_calls = False  # set when the env type refuses --env.task=all

    # --- helpers -------------------------------------------------------------------------

    def say(self, text: str) -> None:
        if not self.quiet:
            with self._print_lock:
                print(text, flush=True)

    def data(self, name: str) -> Path:
        return self.out / "data" / name

    def run_dir(self, key: RunKey) -> Path:
        return self.out / "runs" / key.folder / f"seed{key.seed}"

    def checkpoint(self, key: RunKey) -> Path:
        return self.run_dir(key) / "train" / "checkpoints" / "last" / "pretrained_model"

    def kept(self, done: Path, kind: str, name: str, settings: dict) -> dict | None:
        """A finished stage's result when it was made with ``settings``; None when it is to be (re)run.

        A stage made with other settings is refused, naming every difference, unless ``--redo``
        names its kind. A stage from before settings were kept is compared on the fields it has.
        """
        result = read_json(done)
        if result is None:
            return None
        made = result.get("settings")
        if made is None:  # made before settings were kept: a training's result names its budget and flags
            made = {k: result[k] for k in ("steps", "batch_size", "policy_flags") if kind == "train" and k in result}
        if not (differences := setting_differences(made, settings)):
            return result
        if kind in self.redo:
            self.say(f"  {kind} {name}: made with {'; '.join(differences)}: redone (--redo {kind})")
            done.unlink()
            return None
        raise StageSettingsError(
            f"{kind} {name} in {self.out} was made with {'; '.join(differences)}. Use another --output to keep "
            f"both, or rerun with --redo {kind} to replace it"
            + (" (its evaluation and diagnosis are redone with it)." if kind == "train" else ".")
        )

    def check_stages(self, keys: list[RunKey]) -> None:
        """Before anything runs: every finished stage of ``keys`` matches this run's settings (or is to be redone)."""
        stages = [("train", "train.done.json"), ("eval", "eval.done.json")]
        if self.preset.diagnose_episodes:  # 0: no diagnosis, so a finished one is neither kept nor refused
            stages.append(("diagnose", "diagnose.json"))
        for key in keys:
            for kind, done in stages:
                self.kept(self.run_dir(key) / done, kind, key.name, self.stage_settings(kind, key))

    def stage_settings(self, kind: str, key: RunKey, eval_flags: tuple[str, ...] = ()) -> dict:
        """What makes a stage's result: everything that changes it, nothing that only changes its speed."""
        steps, batch = self.budget(key.method)
        training_flags, test_time_flags = split_test_time([*self.policy_flags(key.method), *key.extra_flags])
        train = {
            "method": key.method,
            "seed": key.seed,
            "steps": steps,
            "batch_size": batch,
            "policy_flags": training_flags,
            "device": self.preset.device,
            "hours_of_play": self.preset.hours_of_play,
            **self.segmentation(),
        }
        if kind == "train":
            return train
        if kind == "eval":
            return {
                "episodes_per_task": self.preset.episodes_per_task,
                "eval_batch_size": self.eval_batch(),
                "eval_flags": list(eval_flags),
                "test_time_flags": test_time_flags,
                "device": self.preset.device,
                "train": train,
            }
        return {"episodes": self.preset.diagnose_episodes, "test_time_flags": test_time_flags, "train": train}

    def segmentation(self) -> dict:
        """How the play is segmented (a setting of the data and of every training on it)."""
        return {"segmentation": self.preset.segmentation, "false_contact": self.preset.false_contact}

    def eval_batch(self) -> int:
        return max(1, min(self.preset.eval_batch_size, self.preset.episodes_per_task))

    def execute(self, label: str, args: list[str], log_name: str, progress: bool = False) -> tuple[str, float]:
        """Run a command, its output to logs/<log_name>.log; a progress line while it runs."""
        log = self.out / "logs" / f"{log_name}.log"
        log.parent.mkdir(parents=True, exist_ok=True)
        started = time.perf_counter()
        with open(log, "w") as handle:
            handle.write("$ " + " ".join(args) + "\n")
            handle.flush()
            with _LIVE_LOCK:
                if _STOP.is_set():
                    raise Interrupted(f"{label}: not started, the benchmark was interrupted")
                process = subprocess.Popen(args, stdout=handle, stderr=subprocess.STDOUT, env=child_env())
                _LIVE.add(process)
            last_report = started
            while process.poll() is None:
                time.sleep(1.0)
                now = time.perf_counter()
                if progress and now - last_report >= 30 and not self.quiet:
                    last_report = now
                    tail = log.read_text(errors="replace")[-4000:]
                    found = PROGRESS.findall(tail)
                    where = f" step {found[-1][0]}/{found[-1][1]}" if found else ""
                    self.say(f"      ... {label}:{where} ({now - started:.0f} s)")
        with _LIVE_LOCK:
            _LIVE.discard(process)
        seconds = time.perf_counter() - started
        text = log.read_text(errors="replace")
        if _STOP.is_set():
            raise Interrupted(f"{label}: stopped (exit {process.returncode}), the benchmark was interrupted")
        if process.returncode:
            raise StageFailedError(f"{label} failed (exit {process.returncode}); last lines of {log}:\n{text[-3000:]}")
        return text, seconds

    # --- data ----------------------------------------------------------------------------

    def play_data(self, name: str, hours: float, seed: int) -> tuple[Path, str]:
        """Record and segment scripted play (skipped when done); returns (segmented root, repo id)."""
        raw, segmented = self.data(name), self.data(f"{name}_segmented")
        raw_repo, seg_repo = f"local/{self.world}_{name}", f"local/{self.world}_{name}_segmented"
        raw_done, seg_done = raw.with_name(f"{name}.done.json"), segmented.with_name(f"{name}_segmented.done.json")
        kind_weights = dict(self.preset.kind_weights)
        wanted = {"hours": hours, "seed": seed, "workers": self.preset.record_workers, "kind_weights": kind_weights}
        made = read_json(raw_done)
        if made is not None and (differences := setting_differences({**RECORDED_BEFORE, **made}, wanted)):
            raise StageSettingsError(
                f"the {name} play in {self.out} was recorded with {'; '.join(differences)}; every run of this folder "
                "trained on it. Use another --output for other play."
            )
        if not raw_done.exists():
            for leftover in (raw, raw.with_name(raw.name + SHARDS_DIR)):  # an interrupted recording's
                shutil.rmtree(leftover, ignore_errors=True)
            self.say(f"  record {hours:g} h of scripted {self.world} play (seed {seed}) -> {raw}")
            args = [
                command_path("plato-record"),
                "--world",
                self.world,
                "--hours",
                str(hours),
                "--root",
                str(raw),
                "--repo-id",
                raw_repo,
                "--seed",
                str(seed),
            ]
            if self.preset.record_workers > 1:
                args += ["--workers", str(self.preset.record_workers)]
            if kind_weights:
                args += ["--kind-weights", *(f"{kind}={weight:g}" for kind, weight in kind_weights.items())]
            _, seconds = self.execute(f"record {name}", args, f"record_{name}")
            write_json(raw_done, {**wanted, "seconds": seconds})
            self.say(f"    done in {seconds:.0f} s")
        wanted = self.segmentation()
        made = read_json(seg_done)
        if made is not None and (differences := setting_differences({**SEGMENTED_BEFORE, **made}, wanted)):
            raise StageSettingsError(
                f"the {name} play in {self.out} was segmented with {'; '.join(differences)}; every run of this "
                "folder trained on it. Use another --output for another segmentation."
            )
        if not seg_done.exists():
            if segmented.exists():
                shutil.rmtree(segmented)
            self.say(
                f"  segment (by {wanted['segmentation']}, {wanted['false_contact']:g} % false contacts) -> {segmented}"
            )
            args = [
                command_path("plato-segment"),
                "--input",
                str(raw),
                "--input-repo-id",
                raw_repo,
                "--output",
                str(segmented),
                "--output-repo-id",
                seg_repo,
            ]
            if wanted["segmentation"] == "motion":
                args.append("--from-motion")
            if wanted["false_contact"]:
                args += ["--false-contact", str(wanted["false_contact"])]
            _, seconds = self.execute(f"segment {name}", args, f"segment_{name}")
            write_json(seg_done, {"seconds": seconds, **wanted})
            self.say(f"    done in {seconds:.0f} s")
        return segmented, seg_repo

    # --- training ------------------------------------------------------------------------

    def budget(self, method: str) -> tuple[int, int]:
        steps, batch = config_budget(self.world, method)
        return (self.preset.steps_for(method) or steps), (self.preset.batch_size or batch)

    def policy_flags(self, method: str) -> list[str]:
        return recipe_flags(self.world, method, self.preset)

    def train(self, key: RunKey, dataset: tuple[Path, str]) -> dict:
        run = self.run_dir(key)
        done = run / "train.done.json"
        settings = self.stage_settings("train", key)
        if (result := self.kept(done, "train", key.name, settings)) is not None:
            self.say(f"  train {key.name}: done before ({result['train_s']:.0f} s), kept")
            return result
        run.mkdir(parents=True, exist_ok=True)
        out = run / "train"
        steps, batch = self.budget(key.method)
        resume_config = self.checkpoint(key) / "train_config.json"
        started_with = run / "train.settings.json"  # an unfinished training resumes only with its own settings
        if resume_config.exists() and read_json(started_with) is not None:
            self.kept(started_with, "train", key.name, settings)
        if not started_with.exists() and out.exists():
            shutil.rmtree(out)  # an unfinished training from before settings were kept: start it again
        if resume_config.exists() and started_with.exists():
            self.say(f"  train {key.name}: resuming from {self.checkpoint(key).resolve().parent.name}")
            args = [command_path("lerobot-train"), f"--config_path={resume_config}", "--resume=true"]
            resumed = True
        else:
            if out.exists():
                shutil.rmtree(out)
            self.say(f"  train {key.name}: {steps} steps x batch {batch} on {self.preset.device}")
            root, repo_id = dataset
            save_freq = steps if steps <= 2000 else max(steps // 4, 1)
            args = [
                command_path("lerobot-train"),
                f"--policy.type={key.method}",
                f"--dataset.repo_id={repo_id}",
                f"--dataset.root={root}",
                *self.policy_flags(key.method),
                *key.extra_flags,
                f"--policy.device={self.preset.device}",
                "--policy.push_to_hub=false",
                f"--batch_size={batch}",
                f"--steps={steps}",
                f"--save_freq={save_freq}",
                f"--log_freq={min(self.preset.log_freq, steps)}",
                f"--num_workers={self.preset.num_workers}",
                f"--seed={key.seed}",
                f"--output_dir={out}",
                f"--job_name={key.folder}_seed{key.seed}",
                "--wandb.enable=false",
            ]
            resumed = False
            write_json(started_with, {"settings": settings})
        log_name = f"train_{key.folder}_seed{key.seed}"
        text, seconds = self.execute(f"train {key.name}", args, log_name, progress=True)
        l1 = [float(m["l1"]) for line in text.splitlines() if (m := L1_LINE.search(line))]
        windows = trained_windows_per_frame(self.checkpoint(key))
        result = {
            "method": key.method,
            "seed": key.seed,
            "steps": steps,
            "batch_size": batch,
            "train_s": seconds,
            "resumed": resumed,
            "policy_flags": settings["policy_flags"],
            "windows_per_frame": windows,
            "final_l1": l1[-1] if l1 else None,
            **throughput(text, batch * windows, steps, seconds),
            "settings": settings,
        }
        write_json(done, result)
        self.say(f"    done in {seconds:.0f} s, {result['samples_per_s']:.0f} samples/s")
        return result

    # --- evaluation ----------------------------------------------------------------------

    def evaluate(self, key: RunKey, eval_flags: tuple[str, ...] = (), label: str = "eval") -> dict:
        """lerobot-eval on every task; ``eval_flags`` (``--env.*``, or a test-time ``--policy.*`` field) and
        ``label`` name another evaluation of the same checkpoint (``runs/.../<label>``, e.g. under world noise)."""
        run = self.run_dir(key)
        done = run / f"{label}.done.json"
        settings = self.stage_settings("eval", key, eval_flags)
        if (result := self.kept(done, "eval", f"{key.name} ({label})", settings)) is not None:
            self.say(f"  eval {key.name}{'' if label == 'eval' else f' ({label})'}: done before, kept")
            return result
        out = run / label
        if out.exists():
            shutil.rmtree(out)
        n = self.preset.episodes_per_task
        batch = self.eval_batch()
        flags = acting_flags(settings["test_time_flags"], eval_flags)
        self.say(f"  eval {key.name}: all tasks in one lerobot-eval call, {n} episodes each (batch {batch})")
        log_name = f"{label}_{key.folder}_seed{key.seed}"
        try:
            if self.single_task_calls:
                raise StageFailedError("task 'all' not supported (seen before)")
            _, seconds = self.execute(
                f"eval {key.name}", self.eval_args(key, "all", n, batch, out, flags), log_name, progress=True
            )
            info = json.loads((out / "eval_info.json").read_text())
        except StageFailedError as error:
            if "'all'" not in str(error):
                raise
            # An env type without multi-task support: one lerobot-eval call per task.
            self.single_task_calls = True
            self.say("    this env type takes one task per call: one lerobot-eval call per task")
            seconds, info = 0.0, {"per_task": [], "per_group": {}, "overall": {}}
            for task in self.tasks:
                _, took = self.execute(
                    f"eval {key.name} {task}",
                    self.eval_args(key, task, n, batch, out / task, flags),
                    f"{log_name}_{task}",
                    progress=True,
                )
                seconds += took
                part = json.loads((out / task / "eval_info.json").read_text())
                for entry in part["per_task"]:
                    info["per_task"].append({**entry, "task_group": task})
                info["per_group"][task] = part["overall"]
            successes = [s for e in info["per_task"] for s in e["metrics"]["successes"]]
            info["overall"] = {"pc_success": 100.0 * sum(successes) / max(len(successes), 1)}
        result = {
            "method": key.method,
            "seed": key.seed,
            "variant": key.variant,
            "eval_flags": list(eval_flags),
            "test_time_flags": settings["test_time_flags"],
            "eval_s": seconds,
            **parse_eval_info(info),
            "settings": settings,
        }
        write_json(done, result)
        summary = ", ".join(f"{t} {v['success']:.0%}" for t, v in result["tasks"].items())
        self.say(f"    done in {seconds:.0f} s: {summary}")
        return result

    def diagnose(self, key: RunKey) -> dict | None:
        """plato-diagnose on the run's checkpoint: success with the prior's and the posterior's z and the
        robot's speed against the goal demos' (the preset's episodes; the play methods only: gc_* have
        no prior)."""
        episodes = self.preset.diagnose_episodes
        if not episodes or key.method not in PLAY_METHODS:
            return None
        run = self.run_dir(key)
        done = run / "diagnose.json"
        settings = self.stage_settings("diagnose", key)
        if (report := self.kept(done, "diagnose", key.name, settings)) is not None:
            self.say(f"  diagnose {key.name}: done before, kept")
            return report
        self.say(f"  diagnose {key.name}: {episodes} episodes per task with the prior's and the posterior's z")
        tmp = run / "diagnose.partial.json"  # write_json uses diagnose.json.tmp
        self.execute(
            f"diagnose {key.name}",
            [
                command_path("plato-diagnose"),
                f"--checkpoint={self.checkpoint(key)}",
                f"--world={self.world}",
                f"--episodes={episodes}",
                f"--output={tmp}",
                *settings["test_time_flags"],
            ],
            f"diagnose_{key.folder}_seed{key.seed}",
            progress=True,
        )
        report = {"method": key.method, "seed": key.seed, **read_json(tmp), "settings": settings}
        write_json(done, report)
        tmp.unlink()
        return report

    def eval_args(
        self, key: RunKey, task: str, n: int, batch: int, out: Path, eval_flags: tuple[str, ...] = ()
    ) -> list[str]:
        return lerobot_eval_args(
            self.checkpoint(key), self.world, task, n, batch, out, key.seed, self.preset.device, eval_flags
        )

    @property
    def tasks(self) -> list[str]:
        return list(WORLDS[self.world].tasks())


def lerobot_eval_args(
    checkpoint: Path,
    world: str,
    task: str,
    n: int,
    batch: int,
    out: Path,
    seed: int,
    device: str = "cpu",
    eval_flags: tuple[str, ...] = (),
) -> list[str]:
    """``lerobot-eval`` of a checkpoint on the benchmark's evaluation seeds: training seed k starts at 100000 + k."""
    return [
        command_path("lerobot-eval"),
        f"--policy.path={checkpoint}",
        f"--env.type={WORLDS[world].env_type}",
        f"--env.task={task}",
        f"--eval.n_episodes={n}",
        f"--eval.batch_size={batch}",
        # Async envs spawn one forkserver process per env and task: minutes of imports on 2 cores.
        "--eval.use_async_envs=false",
        f"--policy.device={device}",
        f"--output_dir={out}",
        f"--seed={100_000 + seed}",
        *eval_flags,
    ]


def throughput(log: str, samples: int, steps: int, seconds: float) -> dict:
    """samples/s = samples per step / (updt_s + data_s) and LeRobot's data share of a step, over the
    log windows after the first (warm-up)."""
    windows = [m for line in log.splitlines() if (m := LOG_LINE.search(line))]
    windows = windows[1:] or windows
    if windows:
        data_s = sum(float(m["data"]) for m in windows) / len(windows)
        step_s = sum(float(m["updt"]) for m in windows) / len(windows) + data_s
        return {
            "step_s": step_s,
            "samples_per_s": samples / step_s if step_s > 0 else float("nan"),
            "data_fraction": data_s / step_s if step_s > 0 else float("nan"),
        }
    return {"step_s": seconds / max(steps, 1), "samples_per_s": samples * steps / seconds, "data_fraction": None}


def parse_eval_info(info: dict) -> dict:
    """Per-task success from eval_info.json: ``per_group`` (one LeRobot task group per world task)."""
    tasks = {}
    for entry in info.get("per_task", []):
        group = entry["task_group"]
        successes = [bool(s) for s in entry["metrics"]["successes"]]
        slot = tasks.setdefault(group, {"successes": []})
        slot["successes"] += successes
    for slot in tasks.values():
        slot["n_episodes"] = len(slot["successes"])
        slot["success"] = sum(slot["successes"]) / max(len(slot["successes"]), 1)
    if not tasks:  # fall back on the per-group aggregates
        for group, value in info.get("per_group", {}).items():
            tasks[group] = {"success": value["pc_success"] / 100.0, "n_episodes": value["n_episodes"]}
    videos = {group: value.get("video_paths", [])[:2] for group, value in info.get("per_group", {}).items()}
    return {"tasks": tasks, "videos": videos, "overall_success": info["overall"]["pc_success"] / 100.0}


def load_benchmark(folder: Path) -> Benchmark:
    """A finished ``plato-benchmark`` folder as it was run (its world and preset), to add runs to it."""
    folder = Path(folder)
    if not (folder / "benchmark.json").exists() or not (folder / "data" / "play_segmented.done.json").exists():
        raise SystemExit(
            f"{folder} is not a finished plato-benchmark folder (no benchmark.json or recorded play); "
            "run plato-benchmark --output it first."
        )
    saved = json.loads((folder / "benchmark.json").read_text())
    fields = saved["preset"]
    preset = Preset(
        **{
            **fields,
            "seeds": tuple(fields["seeds"]),
            "methods": tuple(fields["methods"]),
            "method_steps": tuple(fields.get("method_steps", {}).items()),
            "kind_weights": tuple(fields.get("kind_weights", {}).items()),
        }
    )
    return Benchmark(folder, saved["world"], preset)


def as_dict(preset: Preset) -> dict:
    value = asdict(preset)
    value["seeds"], value["methods"] = list(preset.seeds), list(preset.methods)
    value["method_steps"] = dict(preset.method_steps)
    value["kind_weights"] = dict(preset.kind_weights)
    return value

"""Benchmark presets (budgets); the paper's numbers to put beside them are in each world's registry entry.

``cpu`` (3 methods x 3 seeds, 3,000 steps x 16 frames x 8 windows at lr 3e-3) was chosen from the
learning curve docs/results/block2d_cpu_learning_curve.png; in the 3D worlds it evaluates 10 episodes
per task and seed and diagnoses 3 (each world's ``budgets``, worlds/registry.py). Wall times per preset and world are in
docs/benchmark.md and docs/results. ``paper`` is the paper's scale (15 h of scripted play, the
configs' batch 1024 x 100k steps) for a GPU.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from plato_lerobot.worlds import registry

# The play methods (our recurrent policies with their own window sampler) and LeRobot's ACT /
# Diffusion Policy with a goal (gc_*, docs/benchmark.md "Goal-conditioned ACT and Diffusion Policy").
PLAY_METHODS = ("plato", "play_lmp", "play_gcbc", "plato_pre", "plato_r")
GC_METHODS = ("gc_act", "gc_diffusion")
METHODS = PLAY_METHODS + GC_METHODS
DEFAULT_METHODS = ("plato", "play_lmp", "play_gcbc")
METHOD_NAMES = {
    "plato": "PLATO",
    "plato_pre": "PLATO-PRE",
    "plato_r": "PLATO-R",
    "play_lmp": "Play-LMP",
    "play_gcbc": "Play-GCBC",
    "gc_act": "GC-ACT",
    "gc_diffusion": "GC-Diffusion",
}


@dataclass(frozen=True)
class Preset:
    """One benchmark budget. ``steps``/``batch_size`` None: the world's config (configs/<world>/<m>.json)."""

    name: str
    hours_of_play: float
    heldout_hours: float  # held-out play for the latent t-SNE (a different recording seed)
    steps: int | None
    batch_size: int | None
    optimizer_lr: (
        float | None
    )  # play methods; None: the world's config (the paper's 4e-4 at batch 1024); gc_*: their own
    episodes_per_task: int
    seeds: tuple[int, ...]
    methods: tuple[str, ...] = DEFAULT_METHODS
    # Training steps for single methods, overriding ``steps``: an equal wall-clock budget for methods
    # whose steps cost more (ACT, Diffusion Policy on CPU; docs/benchmark.md "Equal wall-clock budget").
    method_steps: tuple[tuple[str, int], ...] = ()
    windows_per_frame: int = (
        1  # --policy.windows_per_frame (play methods): the networks see batch_size x this many windows
    )
    eval_batch_size: int = 10
    device: str = "cpu"
    record_workers: int = 1
    num_workers: int = 0
    log_freq: int = 50
    tsne_points: int = 300
    diagnose_episodes: int = 0  # plato-diagnose episodes per task and run (prior vs posterior z, robot speed); 0: none
    description: str = ""
    # How plato-segment finds interactions: "contact" (the recorded sensor) or "motion" (--from-motion: the robot's
    # state and the tracked object state, docs/segmentation.md).
    segmentation: str = "contact"
    false_contact: float = 0.0  # plato-segment --false-contact: % of the interactions made false (the paper's ablation)
    # plato-record --kind-weights of both plays: (kind, weight) pairs, () for the kinds drawn uniformly.
    kind_weights: tuple[tuple[str, float], ...] = ()

    def steps_for(self, method: str) -> int | None:
        return dict(self.method_steps).get(method, self.steps)

    def with_overrides(self, **overrides) -> Preset:
        return replace(self, **{k: v for k, v in overrides.items() if v is not None})


PRESETS: dict[str, Preset] = {
    "smoke": Preset(
        "smoke",
        hours_of_play=0.03,
        heldout_hours=0.0,
        steps=10,
        batch_size=8,
        optimizer_lr=None,
        episodes_per_task=2,
        seeds=(0,),
        eval_batch_size=2,
        log_freq=5,
        tsne_points=100,
        diagnose_episodes=1,
        description="a few minutes on 2 cores: checks every stage, numbers mean nothing",
    ),
    # The cpu recipe on the cpu preset's play, stopped at 2,000 steps: on the learning curve
    # (docs/results/block2d_cpu_learning_curve.json) PLATO is 9 points ahead of Play-LMP there.
    "demo": Preset(
        "demo",
        hours_of_play=2.0,
        heldout_hours=0.1,
        steps=2000,
        batch_size=16,
        optimizer_lr=3e-3,
        episodes_per_task=10,
        seeds=(0,),
        windows_per_frame=8,
        eval_batch_size=10,
        record_workers=2,
        log_freq=100,
        tsne_points=300,
        diagnose_episodes=3,
        description="the README's main job: the cpu recipe for 2,000 steps, 1 seed, 10 episodes per task",
    ),
    "cpu": Preset(
        "cpu",
        hours_of_play=2.0,
        heldout_hours=0.2,
        steps=3000,
        batch_size=16,
        optimizer_lr=3e-3,
        episodes_per_task=20,
        seeds=(0, 1, 2),
        windows_per_frame=8,
        eval_batch_size=10,
        record_workers=2,
        log_freq=200,
        tsne_points=400,
        diagnose_episodes=10,
        description="3 methods x 3 seeds, about 32 minutes on 2 cores with --jobs 2; resumable, run it in the background",
    ),
    "paper": Preset(
        "paper",
        hours_of_play=15.0,
        heldout_hours=0.5,
        steps=None,
        batch_size=None,
        optimizer_lr=None,
        episodes_per_task=100,
        seeds=(0, 1, 2),
        methods=PLAY_METHODS,
        eval_batch_size=50,
        device="cuda",
        record_workers=8,
        num_workers=4,
        log_freq=200,
        tsne_points=500,
        diagnose_episodes=20,
        description="the paper's scale (15 h scripted play, batch 1024 x 100k steps, 5 methods x 3 seeds), for a GPU",
    ),
}


def preset_for(name: str, world: str) -> Preset:
    """The preset ``name`` as ``world`` runs it (the world's budget for it applied, worlds/registry.py)."""
    return PRESETS[name].with_overrides(**registry.world(world).budgets.get(name, {}))


def paper_value(world: str, method: str, task: str) -> tuple[float, float] | None:
    paper = registry.world(world).paper
    return paper.value(method, task) if paper else None


def task_title(world: str, task: str) -> str:
    paper = registry.world(world).paper
    return paper.title(task) if paper else task

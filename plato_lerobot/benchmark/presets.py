"""Benchmark presets (budgets) and the paper's numbers to put side by side (docs/reference.md, 'Paper results').

``cpu`` (3 methods x 3 seeds, 3,000 steps x 16 frames x 8 windows at lr 3e-3) was chosen from the
learning curve docs/results/block2d_cpu_learning_curve.png; in the 3D worlds it evaluates 10 episodes
per task and seed and diagnoses 3 (WORLD_BUDGETS). Wall times per preset and world are in
docs/benchmark.md and docs/results. ``paper`` is the paper's scale (15 h of scripted play, the
configs' batch 1024 x 100k steps) for a GPU.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from plato_lerobot.envs.registry import WORLDS as REGISTRY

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
    optimizer_lr: float | None  # play methods; None: the world's config (the paper's 4e-4 at batch 1024); gc_*: their own
    episodes_per_task: int
    seeds: tuple[int, ...]
    methods: tuple[str, ...] = DEFAULT_METHODS
    # Training steps for single methods, overriding ``steps``: an equal wall-clock budget for methods
    # whose steps cost more (ACT, Diffusion Policy on CPU; docs/benchmark.md "Equal wall-clock budget").
    method_steps: tuple[tuple[str, int], ...] = ()
    windows_per_frame: int = 1  # --policy.windows_per_frame (play methods): the networks see batch_size x this many windows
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

    def steps_for(self, method: str) -> int | None:
        return dict(self.method_steps).get(method, self.steps)

    def with_overrides(self, **overrides) -> Preset:
        return replace(self, **{k: v for k, v in overrides.items() if v is not None})


PRESETS: dict[str, Preset] = {
    "smoke": Preset(
        "smoke", hours_of_play=0.03, heldout_hours=0.0, steps=10, batch_size=8, optimizer_lr=None, episodes_per_task=2,
        seeds=(0,), eval_batch_size=2, log_freq=5, tsne_points=100, diagnose_episodes=1,
        description="a few minutes on 2 cores: checks every stage, numbers mean nothing",
    ),
    "demo": Preset(
        "demo", hours_of_play=0.5, heldout_hours=0.1, steps=1500, batch_size=32, optimizer_lr=None, episodes_per_task=10,
        seeds=(0,), eval_batch_size=10, log_freq=100, tsne_points=300, diagnose_episodes=5,
        description="about 15 minutes on 2 cores: the README's main job (1 seed, short training)",
    ),
    "cpu": Preset(
        "cpu", hours_of_play=2.0, heldout_hours=0.2, steps=3000, batch_size=16, optimizer_lr=3e-3, episodes_per_task=20,
        seeds=(0, 1, 2), windows_per_frame=8, eval_batch_size=10, record_workers=2, log_freq=200, tsne_points=400,
        diagnose_episodes=10,
        description="3 methods x 3 seeds, about 32 minutes on 2 cores with --jobs 2; resumable, run it in the background",
    ),
    "paper": Preset(
        "paper", hours_of_play=15.0, heldout_hours=0.5, steps=None, batch_size=None, optimizer_lr=None, episodes_per_task=100,
        seeds=(0, 1, 2), methods=PLAY_METHODS, eval_batch_size=50, device="cuda", record_workers=8, num_workers=4,
        log_freq=200, tsne_points=500, diagnose_episodes=20,
        description="the paper's scale (15 h scripted play, batch 1024 x 100k steps, 5 methods x 3 seeds), for a GPU",
    ),
}

# A budget a world needs beyond its preset. A 3D evaluation episode costs about 5 s of pybullet
# against 0.2 s in Block2D (docs/results/block2d_cpu.md, eval time per seed), so the 3D cpu preset
# evaluates 10 episodes per task and seed (30 per task and method over the 3 seeds) to fit 2 hours
# of 2 cores; training keeps Block2D's 3,000 x 16 x 8 windows at lr 3e-3.
WORLD_BUDGETS: dict[tuple[str, str], dict] = {
    ("cpu", world): {"episodes_per_task": 10, "diagnose_episodes": 3,
                     "description": "3 methods x 3 seeds, 10 episodes per task and seed, about 3 h on 2 cores "
                                    "with --jobs 2; resumable, run it in the background"}
    for world in ("block3d_flat", "block3d_platforms", "mug3d_platforms", "playroom3d")
}


def preset_for(name: str, world: str) -> Preset:
    """The preset ``name`` as ``world`` runs it (WORLD_BUDGETS applied)."""
    return PRESETS[name].with_overrides(**WORLD_BUDGETS.get((name, world), {}))


# --- the paper's numbers (docs/reference.md, 'Paper results'), success %, mean (std-err) over 3 seeds
# world -> (task columns in our names, paper column titles, {method: [(mean, se), ...]})
PAPER: dict[str, dict] = {
    "block2d": {
        "source": "PLATO (CoRL 2022), appendix D.1, Block2D success rates, scripted play",
        "tasks": ["push_left", "push_right", "pull_left", "pull_right", "lift", "tip", "side_rotate"],
        "titles": ["Push-L", "Push-R", "Pull-L", "Pull-R", "Lift", "Tip", "Side-Rot"],
        "methods": {
            "play_gcbc": [(74.4, 4.4), (84.5, 2.9), (30.0, 4.8), (18.6, 3.4), (47.8, 2.6), (72.8, 3.8), (37.3, 1.0)],
            "play_lmp": [(87.5, 1.5), (89.9, 1.0), (36.5, 8.5), (17.9, 4.0), (42.0, 2.6), (81.0, 2.0), (29.0, 2.7)],
            "plato_r": [(83.9, 4.0), (86.6, 6.12), (25.4, 4.5), (38.1, 0.5), (50.2, 4.0), (79.4, 2.6), (44.2, 2.7)],
            "plato_pre": [(95.9, 1.9), (95.7, 1.0), (66.0, 11.9), (67.1, 7.4), (80.9, 7.1), (84.3, 1.6), (59.0, 0.9)],
            "plato": [(99.1, 0.5), (98.8, 1.2), (69.0, 3.8), (81.4, 3.0), (71.5, 2.3), (86.9, 3.6), (73.8, 1.0)],
        },
    },
    "block3d_flat": {
        "source": "PLATO (CoRL 2022), appendix D.1, Block3D-Flat success rates",
        "tasks": ["push_forward", "push_left", "push_backward", "push_right", "rotate_pos", "rotate_neg"],
        "titles": ["Push-F", "Push-L", "Push-B", "Push-R", "Rot(+)", "Rot(-)"],
        "methods": {
            "play_gcbc": [(71.3, 3.0), (65.7, 10.0), (57.5, 11.2), (50.1, 7.8), (53.7, 2.6), (42.4, 1.9)],
            "play_lmp": [(68.0, 4.5), (63.0, 4.4), (50.6, 2.3), (28.0, 9.0), (39.6, 3.2), (40.7, 3.4)],
            "plato": [(77.4, 4.3), (89.4, 5.5), (74.0, 4.7), (84.0, 5.0), (83.3, 4.4), (78.6, 6.7)],
        },
    },
    "block3d_platforms": {
        "source": "PLATO (CoRL 2022), appendix D.1, Block3D-Platforms success rates",
        "tasks": ["push_forward", "push_left", "push_backward", "push_right",
                  "lift_forward", "lift_left", "lift_backward", "lift_right"],
        "titles": ["Push-F", "Push-L", "Push-B", "Push-R", "Lift-F", "Lift-L", "Lift-B", "Lift-R"],
        "methods": {
            "play_gcbc": [(95.5, 1.5), (69.7, 10.4), (81.8, 6.7), (83.4, 5.6), (18.2, 10.0), (40.8, 11.4), (31.9, 2.3),
                          (24.6, 9.8)],
            "play_lmp": [(84.7, 7.3), (85.3, 3.4), (90.0, 2.9), (91.2, 2.6), (47.2, 5.6), (55.1, 4.6), (48.6, 10.9),
                         (51.8, 13.6)],
            "plato": [(98.3, 0.4), (97.2, 1.4), (97.8, 2.2), (99.7, 0.3), (75.6, 1.9), (94.0, 2.0), (81.0, 1.1),
                      (92.8, 1.7)],
        },
    },
    "mug3d_platforms": {
        "source": "PLATO (CoRL 2022), appendix D.1, Mug3D-Platform success rates (first block: full yaw range)",
        "tasks": ["push_forward", "push_left", "push_backward", "push_right", "rotate_pos", "rotate_neg",
                  "lift_forward", "lift_left", "lift_backward", "lift_right"],
        "titles": ["Push-F", "Push-L", "Push-B", "Push-R", "Rot(+)", "Rot(-)", "Lift-F", "Lift-L", "Lift-B", "Lift-R"],
        "methods": {
            "play_gcbc": [(83.7, 1.3), (91.3, 1.5), (86.3, 5.4), (93.0, 2.5), (78.7, 5.8), (81.0, 0.6), (11.1, 6.4),
                          (27.7, 2.7), (4.4, 2.5), (20.6, 1.3)],
            "play_lmp": [(85.0, 2.6), (87.6, 3.8), (89.9, 0.6), (90.6, 3.1), (51.3, 5.2), (63.3, 3.2), (59.3, 5.8),
                         (74.3, 4.7), (51.7, 6.6), (64.8, 5.3)],
            "plato": [(94.7, 0.9), (92.0, 2.1), (97.2, 1.0), (98.7, 0.7), (81.3, 2.5), (86.3, 6.1), (81.7, 0.3),
                      (84.3, 3.0), (76.7, 10.0), (85.2, 3.6)],
        },
        # Second block (one seed each, no std-err): trained on the (S) 90-degree yaw cut, tested on it
        # (S) and on the full range (S+); env argument yaw_range = "subset" / "full".
        "generalisation": {
            "play_lmp (S)": [100, 100, 92.7, 100, 84.8, 85.5, 67.6, 70.9, 70.1, 87.7],
            "plato (S)": [100, 100, 97.4, 100, 100, 100, 92.3, 90.2, 82.4, 85.6],
            "play_lmp (S+)": [66.8, 76.0, 75.8, 64.6, 62.5, 87.1, 47.3, 44.8, 35.3, 34.9],
            "plato (S+)": [88.3, 87.1, 77.4, 90.9, 87.4, 86.7, 64.4, 71.0, 52.4, 72.3],
        },
    },
    "playroom3d": {
        "source": "PLATO (CoRL 2022), appendix D.1, Playroom3D success rates",
        "tasks": ["push_left", "push_right", "cabinet_open", "cabinet_close", "drawer_open", "drawer_close",
                  "to_cabinet", "to_drawer", "from_cabinet", "from_drawer"],
        "titles": ["Push-L", "Push-R", "Cab-O", "Cab-C", "Dr-O", "Dr-C", "To-Cab", "To-Dr", "Fr-Cab", "Fr-Dr"],
        "methods": {  # PLATO Cab-C: the paper prints its std-err as "6/9" (docs/reference.md, "Paper results")
            "play_gcbc": [(29.1, 3.5), (52.9, 4.0), (47.7, 21.4), (1.2, 1.2), (86.7, 6.4), (22.5, 11.0), (52.2, 12.0),
                          (60.6, 10.0), (6.3, 4.1), (3.7, 0.3)],
            "play_lmp": [(25.5, 2.5), (60.3, 10.5), (61.2, 8.3), (0.0, 0.0), (65.3, 13.0), (27.2, 13.0), (34.7, 6.2),
                         (45.5, 7.1), (1.0, 1.0), (19.7, 6.5)],
            "plato": [(76.3, 15.0), (66.7, 15.0), (100.0, 0.0), (78.7, 6.9), (100.0, 0.0), (100.0, 0.0), (77.3, 3.7),
                      (60.4, 2.0), (11.7, 1.8), (58.3, 3.5)],
        },
    },
}

# The worlds the benchmark runs: every registered world.
BENCHMARK_WORLDS = tuple(REGISTRY)
# world -> (LeRobot env type, world module with TASKS, configs folder), read from the world registry
# (plato_lerobot/envs/registry.py)
WORLDS: dict[str, dict] = {
    name: {"env_type": spec.env_type, "module": spec.benchmark_tasks, "configs": spec.configs}
    for name, spec in ((name, REGISTRY[name]) for name in BENCHMARK_WORLDS)
}


def paper_value(world: str, method: str, task: str) -> tuple[float, float] | None:
    table = PAPER.get(world)
    if not table or method not in table["methods"] or task not in table["tasks"]:
        return None
    return table["methods"][method][table["tasks"].index(task)]


def task_title(world: str, task: str) -> str:
    table = PAPER.get(world)
    if table and task in table["tasks"]:
        return table["titles"][table["tasks"].index(task)]
    return task



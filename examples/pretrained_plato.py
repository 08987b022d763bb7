# %% [markdown]
# # A trained PLATO policy on Block2D
#
# What a researcher does first with a checkpoint: load it with LeRobot's `from_pretrained` and its
# processors, roll it out on a few Block2D tasks, look at success and a GIF of an episode, and plot
# the prior's latent plans for a few goals. Every method of the package runs here: `plato`
# (`plato_pre`, `plato_r`), `play_lmp`, `play_gcbc`, and LeRobot's ACT / Diffusion Policy with a
# goal, `gc_act` / `gc_diffusion` (the latent plot is for the latent-plan methods only).
#
# `CHECKPOINT` is, by default, the PLATO that ships in `pretrained/block2d/plato` (seed 0 of the
# benchmark's `cpu` preset, with its model card). It can be any local `pretrained_model` folder
# (e.g. the one `make demo` trains: `outputs/demo/runs/plato/seed0/train/checkpoints/last/pretrained_model`)
# or a Hub id (`user/plato_block2d`): set it here or with the environment variable `PLATO_CHECKPOINT`.
# The policy type is read from the checkpoint's `config.json`; `PLATO_POLICY_TYPE` (e.g. `gc_act`)
# states it instead, and a checkpoint of another type is refused.
# This file is also a plain script (`python examples/pretrained_plato.py`), which the tests run;
# `examples/pretrained_plato.ipynb` holds the same cells.

# %%
import os
from pathlib import Path

import gymnasium as gym
import matplotlib
import numpy as np
import torch

if "ipykernel" not in __import__("sys").modules:
    matplotlib.use("Agg")  # a plain script writes PNG files instead of showing figures
import matplotlib.pyplot as plt
from lerobot.configs.policies import PreTrainedConfig
from lerobot.policies.factory import get_policy_class, make_pre_post_processors

import plato_lerobot  # noqa: F401  registers the policies, plato/Block2D-v0 and --env.type=plato_block2d
from plato_lerobot import features as F
from plato_lerobot.policies.common.checkpoint_check import require_safe_checkpoint

SHIPPED = "pretrained/block2d/plato"  # from the repository's root; the notebook runs in examples/
CHECKPOINT = os.environ.get("PLATO_CHECKPOINT", SHIPPED if Path(SHIPPED).exists() else f"../{SHIPPED}")
POLICY_TYPE = os.environ.get("PLATO_POLICY_TYPE")  # None: the type in the checkpoint's config.json
TASKS = os.environ.get("PLATO_TASKS", "push_left,push_right,lift,tip").split(",")
EPISODES = int(os.environ.get("PLATO_EPISODES", "5"))
OUT = Path(os.environ.get("PLATO_EXAMPLE_OUT", "outputs/example"))
OUT.mkdir(parents=True, exist_ok=True)
torch.set_num_threads(1)

# %% [markdown]
# ## Load the policy and its processors
# The policy type (`plato`, `play_lmp`, `gc_act`, ...) is read from the checkpoint's `config.json`;
# the pre-processor normalises observations with the training statistics (for `gc_*` it then
# appends the goal to the object state, as in training), the post-processor un-normalises the
# waypoint action.

# %%
CHECKPOINT = str(require_safe_checkpoint(CHECKPOINT))  # processor classes and files checked before anything loads
config = PreTrainedConfig.from_pretrained(CHECKPOINT)
if POLICY_TYPE is not None and config.type != POLICY_TYPE:
    raise SystemExit(f"{CHECKPOINT} holds a '{config.type}' policy, not '{POLICY_TYPE}'")
policy = get_policy_class(config.type).from_pretrained(CHECKPOINT)
policy.config.device = "cpu"
policy.to("cpu").eval()
preprocess, postprocess = make_pre_post_processors(
    policy.config, pretrained_path=CHECKPOINT, preprocessor_overrides={"device_processor": {"device": "cpu"}}
)
chunk = {"gc_act": ("chunk_size", "n_action_steps"), "gc_diffusion": ("horizon", "n_action_steps")}.get(
    config.type, ("horizon", "replan_horizon")
)
print(
    f"{config.type}: {sum(p.numel() for p in policy.parameters()):,} parameters, "
    + ", ".join(f"{name} {getattr(config, name)}" for name in chunk)
)


# %% [markdown]
# ## Roll out
# Observations are used exactly as the world returns them: unbatched arrays, the goal included
# (`observation.goal`); the pre-processor batches state and object state and the 1-D goal is
# broadcast (by the policy, or by the `gc_*` goal step).


# %%
def to_policy(obs: dict) -> dict:
    return {key: torch.as_tensor(obs[env_key], dtype=torch.float32) for env_key, key in F.ENV_TO_DATASET_KEY.items()}


def rollout(task: str, seed: int, frames: list | None = None) -> bool:
    env = gym.make("plato/Block2D-v0", task=task, render_mode="rgb_array", render_size=160)
    obs, info = env.reset(seed=seed)
    policy.reset()
    success = False
    while True:
        if frames is not None:
            frames.append(env.render())
        with torch.no_grad():
            action = postprocess(policy.select_action(preprocess(to_policy(obs))))
        obs, _, terminated, truncated, info = env.step(action[0].numpy())
        success = success or bool(info.get(F.INFO_IS_SUCCESS, False))
        if terminated or truncated:
            env.close()
            return success


success = {task: np.mean([rollout(task, seed) for seed in range(EPISODES)]) for task in TASKS}
for task, rate in success.items():
    print(f"{task:<12} success {rate:.0%} ({EPISODES} episodes)")

# %% [markdown]
# ## Watch one episode

# %%
from PIL import Image  # noqa: E402

frames: list = []
rollout(TASKS[0], seed=0, frames=frames)
gif = OUT / f"{TASKS[0]}.gif"
images = [Image.fromarray(frame) for frame in frames]
images[0].save(gif, save_all=True, append_images=images[1:], duration=1000 // F.FPS, loop=0)
print(f"{len(frames)} frames -> {gif}")
try:
    from IPython import get_ipython
    from IPython.display import Image as ShowImage, display

    if get_ipython() is not None:
        display(ShowImage(filename=str(gif)))
except ImportError:
    pass

# %% [markdown]
# ## The prior's latent plans for a few goals
# For many random starts of each task, the prior's mean z for (object state, goal): goals of the
# same kind should map to neighbouring plans. Shown in the first two principal components.

# %%
latents, labels = [], []
for task in TASKS if getattr(policy, "latent_dim", 0) and hasattr(policy, "prior") else []:
    env = gym.make("plato/Block2D-v0", task=task, render_mode=None)
    for seed in range(max(EPISODES, 8)):
        obs, _ = env.reset(seed=1000 + seed)
        batch = preprocess(to_policy(obs))
        robot, objects = batch[F.OBS_STATE], batch[F.OBS_ENV_STATE]
        goal = batch[F.OBS_GOAL].reshape(1, -1)
        with torch.no_grad():
            latents.append(policy.prior(policy.prior_input(robot, objects, goal)).mean[0].numpy())
        labels.append(task)
    env.close()
if not latents:
    print(f"{config.type} has no latent plan: nothing to plot")

if latents:
    z = np.stack(latents)
    z = z - z.mean(0)
    pcs = z @ np.linalg.svd(z, full_matrices=False)[2][:2].T
    fig, ax = plt.subplots(figsize=(4.5, 4))
    for task in TASKS:
        mask = np.array(labels) == task
        ax.scatter(pcs[mask, 0], pcs[mask, 1], s=14, label=task)
    ax.set_title("prior mean z per goal (PCA)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(OUT / "prior_latents.png", dpi=110)
    print(f"prior latents of {len(z)} goals -> {OUT / 'prior_latents.png'}")
    plt.show()

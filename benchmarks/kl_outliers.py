"""Where a latent policy's KL spikes come from: per-sample KL of a checkpoint over many training draws,
by the largest |normalised input| of the sample (docs/training.md, "KL spikes in 3D").

    python benchmarks/kl_outliers.py --checkpoint runs/plato/seed0/train/checkpoints/000750/pretrained_model \\
        --dataset data/play_segmented [--repo-id local/block3d_flat_play_segmented] [--draws 40] [--batch 512]

Draws come from the policy's own training sampler (the segmented dataset on disk, normalised with
the checkpoint's statistics), so they are what ``lerobot-train`` fed it. Run it on the checkpoints
before and after a spike in the training log (``kl:`` jumps by orders of magnitude).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch
from lerobot.datasets import LeRobotDatasetMetadata
from lerobot.policies.factory import get_policy_class
from tqdm import tqdm

import lerobot_policy_plato  # noqa: F401  (registers the policy types)
from plato_lerobot.features import OBS_ENV_STATE
from plato_lerobot.policies.common.networks import kl_per_sample

INPUT_BANDS = ((0, 5), (5, 10), (10, 20), (20, 50), (50, np.inf))  # max |normalised input|, in stds


def per_sample_kl(policy, rng: np.random.Generator, draws: int, batch: int) -> dict[str, np.ndarray]:
    """KL, the sample's largest |normalised object-state input| (window or goal), its entry and the smallest stds."""
    out = {name: [] for name in ("kl", "max_input", "entry", "prior_std", "posterior_std")}
    with torch.no_grad():
        for _ in tqdm(range(draws), desc="KL per sample", unit="batch"):
            sample = policy.draw(rng, batch)
            posterior = policy.posterior(policy.posterior_input(sample))
            first = sample.main
            prior = policy.prior(policy.prior_input(first.robot[:, 0], first.objects[:, 0], first.goal))
            window = torch.maximum(first.objects.abs().amax(dim=1), first.goal.abs())
            out["kl"].append(kl_per_sample(posterior, prior).numpy())
            out["max_input"].append(window.amax(-1).numpy())
            out["entry"].append(window.argmax(-1).numpy())
            out["prior_std"].append(prior.stddev.amin(-1).numpy())
            out["posterior_std"].append(posterior.stddev.amin(-1).numpy())
    return {name: np.concatenate(values) for name, values in out.items()}


def report(values: dict[str, np.ndarray], names: list[str]) -> str:
    kl, big = values["kl"], values["max_input"]
    lines = [
        f"{len(kl)} samples: KL median {np.median(kl):.1f}, p99 {np.percentile(kl, 99):.1f}, max {kl.max():.3g}",
        "max |input| (std)  samples  KL median     KL p99     KL max",
    ]
    for low, high in INPUT_BANDS:
        band = (big >= low) & (big < high)
        if band.any():
            lines.append(
                f"[{low:>3g}, {high:>4g})  {band.sum():8d}  {np.median(kl[band]):9.1f}  {np.percentile(kl[band], 99):9.3g}"
                f"  {kl[band].max():9.3g}"
            )
    lines.append("largest KL: KL, max |input|, its entry, smallest prior std, smallest posterior std")
    for i in np.argsort(kl)[::-1][:8]:
        lines.append(
            f"  {kl[i]:9.3g}  {big[i]:6.1f}  {names[values['entry'][i]]:>6}  {values['prior_std'][i]:.2g}"
            f"  {values['posterior_std'][i]:.2g}"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--checkpoint", type=Path, required=True, help="a pretrained_model folder")
    parser.add_argument("--dataset", type=Path, required=True, help="the segmented play it was trained on")
    parser.add_argument("--repo-id", default=None, help="default: local/<folder name>")
    parser.add_argument("--draws", type=int, default=40)
    parser.add_argument("--batch", type=int, default=512)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    if not (args.checkpoint / "config.json").exists():
        raise SystemExit(f"{args.checkpoint} holds no config.json: pass a pretrained_model folder of lerobot-train.")
    if not (args.dataset / "meta" / "info.json").exists():
        raise SystemExit(f"{args.dataset} is not a LeRobotDataset folder (no meta/info.json).")
    meta = LeRobotDatasetMetadata(args.repo_id or f"local/{args.dataset.name}", root=args.dataset)
    policy_type = json.loads((args.checkpoint / "config.json").read_text())["type"]
    policy = get_policy_class(policy_type).from_pretrained(str(args.checkpoint), dataset_meta=meta)
    if not getattr(policy, "latent_dim", 0):
        raise SystemExit(f"{policy_type} has no latent, so no KL: use plato, plato_pre, plato_r or play_lmp.")
    policy.eval()
    names = list(meta.features[OBS_ENV_STATE]["names"])
    print(report(per_sample_kl(policy, np.random.default_rng(args.seed), args.draws, args.batch), names))


if __name__ == "__main__":
    main()

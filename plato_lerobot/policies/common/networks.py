"""The networks of the released code's LMP family (docs/reference.md, 'Networks'), shared by all three methods.

* posterior E: 2-layer bidirectional GRU, read out at the last time index, 2-layer MLP head;
* prior E': MLP with 3 hidden layers;
* policy pi: 2-layer GRU with an MLP head, fed (r_t, o_t, o_g[, z]) at every step; its output is read
  by a waypoint head: the waypoint itself, trained with L1 (as released), or a mixture of waypoints.
Both encoders end in the same diagonal Gaussian head. PyTorch default initialisation.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn
from torch.distributions import Normal

STD_MIN, STD_MAX = 1e-6, 1e6  # the released Gaussian head clamps softplus(std) to this range


def mlp(in_dim: int, width: int, hidden_layers: int, out_dim: int) -> nn.Sequential:
    """``hidden_layers`` x (Linear, ReLU), then a linear output layer."""
    layers: list[nn.Module] = []
    for i in range(hidden_layers):
        layers += [nn.Linear(in_dim if i == 0 else width, width), nn.ReLU()]
    layers.append(nn.Linear(width if hidden_layers else in_dim, out_dim))
    return nn.Sequential(*layers)


def gaussian(params: Tensor) -> Normal:
    """Diagonal Gaussian from a ``(..., 2 |z|)`` vector: first half mean, second softplus std."""
    mean, raw_std = params.chunk(2, dim=-1)
    return Normal(mean, nn.functional.softplus(raw_std).clamp(STD_MIN, STD_MAX))


class PosteriorEncoder(nn.Module):
    """q(z | tau): bidirectional GRU over a window of states.

    Read-out as in the released code: the output at the *last* time index, whose
    forward half has seen the whole window and whose backward half only the last frame.
    """

    def __init__(self, in_dim: int, hidden_size: int, latent_dim: int):
        super().__init__()
        self.gru = nn.GRU(in_dim, hidden_size, num_layers=2, batch_first=True, bidirectional=True)
        self.head = mlp(2 * hidden_size, 2 * hidden_size, 1, 2 * latent_dim)

    def forward(self, states: Tensor) -> Normal:
        out, _ = self.gru(states)
        return gaussian(self.head(out[:, -1]))


class PriorEncoder(nn.Module):
    """p(z | first state, goal): MLP with three hidden layers of width W."""

    def __init__(self, in_dim: int, width: int, latent_dim: int):
        super().__init__()
        self.net = mlp(in_dim, width, 3, 2 * latent_dim)

    def forward(self, inputs: Tensor) -> Normal:
        return gaussian(self.net(inputs))


class RecurrentPolicy(nn.Module):
    """pi(a_t | r_t, o_t, o_g[, z]): deterministic 2-layer GRU + MLP head (no tanh)."""

    def __init__(self, in_dim: int, hidden_size: int, head_size: int, head_layers: int, out_dim: int):
        super().__init__()
        self.gru = nn.GRU(in_dim, hidden_size, num_layers=2, batch_first=True)
        self.head = mlp(hidden_size, head_size, head_layers, out_dim)

    def forward(self, inputs: Tensor, hidden: Tensor | None = None) -> tuple[Tensor, Tensor]:
        """``inputs`` (B, T, in_dim) -> actions (B, T, out_dim) and the GRU state to carry on."""
        out, hidden = self.gru(inputs, hidden)
        return self.head(out), hidden


def l1_per_step(action: Tensor, target: Tensor) -> Tensor:
    """Mean |a_hat - a| over the action dims."""
    return (action - target).abs().mean(dim=-1)


class L1Waypoint:
    """The released head: the network's output is the (normalised) waypoint, trained with L1."""

    def __init__(self, action_dim: int):
        self.out_dim = action_dim

    def loss(self, out: Tensor, target: Tensor) -> Tensor:
        return l1_per_step(out, target)

    def action(self, out: Tensor) -> Tensor:
        return out


class WaypointMixture:
    """K candidate waypoints and their log-weights: a mixture of Laplace densities with one fixed scale.

    Why: where the play holds two next moves for one state (Block2D's reach stops beside the block,
    then the tip's strike starts; docs/notes.md, "Block2D Tip, measured"), an L1 regression settles
    between them and the robot glides into the block at half the strike's speed. Each of the K
    components can take one of the moves, and the weights say which is likely.

    The loss per step is ``-(b / D) log sum_k pi_k exp(-|a - mu_k|_1 / b)`` (D action dims, scale b):
    with K = 1 it is the L1 head's loss exactly, so the loss keeps the L1 head's
    scale against PLATO's KL and the changepoint weight; as b falls it tends to the L1 of the nearest
    component plus b/D times the weights' cross-entropy. Components closer than about b act as one.
    At test time the action is the mean of the most likely component: no sampling, so an evaluation
    stays a pure function of its seed.
    """

    def __init__(self, action_dim: int, components: int, scale: float):
        self.action_dim, self.components, self.scale = action_dim, components, scale
        self.out_dim = components * (action_dim + 1)

    def split(self, out: Tensor) -> tuple[Tensor, Tensor]:
        """``out`` (..., K (D + 1)) -> log-weights (..., K) and means (..., K, D)."""
        logits, means = out.split([self.components, self.components * self.action_dim], dim=-1)
        return logits.log_softmax(dim=-1), means.unflatten(-1, (self.components, self.action_dim))

    def loss(self, out: Tensor, target: Tensor) -> Tensor:
        log_weights, means = self.split(out)
        distance = (means - target[..., None, :]).abs().sum(dim=-1)  # (..., K)
        return -(self.scale / self.action_dim) * torch.logsumexp(log_weights - distance / self.scale, dim=-1)

    def action(self, out: Tensor) -> Tensor:
        log_weights, means = self.split(out)
        best = log_weights.argmax(dim=-1, keepdim=True)[..., None].expand(*means.shape[:-2], 1, self.action_dim)
        return means.gather(-2, best).squeeze(-2)


def waypoint_head(action_head: str, action_dim: int, components: int, scale: float) -> L1Waypoint | WaypointMixture:
    """The policy's output head named by the config's ``action_head``."""
    if action_head == "mixture":
        return WaypointMixture(action_dim, components, scale)
    return L1Waypoint(action_dim)


def kl_per_sample(posterior: Normal, prior: Normal) -> Tensor:
    """KL(q || p) in closed form, summed over latent dims (the batch mean is the loss; docs/reference.md, 'Losses')."""
    return torch.distributions.kl_divergence(posterior, prior).sum(-1)

"""The in-memory samplers against exact distributions enumerated from docs/reference.md, 'Window sampling'.

The reference is written the slow, obvious way, per interaction, from that description (not
from the vectorised code): it enumerates every outcome (interaction, tau^(i) start, tau^(-)
start, goal) with its exact probability. Many vectorised draws must fit it (chi-square).
"""

from __future__ import annotations

from collections import Counter
from fractions import Fraction

import numpy as np
import pytest

from plato_lerobot.datasets import segment as seg
from plato_lerobot.features import OBS_ENV_STATE, SEGMENTATION_COLUMNS
from plato_lerobot.policies.common.sampler import (
    InteractionSampler,
    NotSegmentedError,
    PlayFrames,
    ShortEpisodesError,
    WindowSampler,
)

H, S = 8, 4
DRAWS = 200_000


def synthetic_frames() -> tuple[PlayFrames, list[tuple[int, int, int, int, int, int]]]:
    """Three short episodes with contacts at the start, the middle, back to back and at the very end.

    Returns the frames and the interactions as (episode first frame, L, start, cs, ce, end).
    """
    lengths = [40, 30, 25]
    runs = [[(2, 4), (14, 20)], [(5, 6), (13, 14), (27, 29)], [(10, 24)]]  # raw inclusive runs
    contact = np.concatenate([contact_of(n, r) for n, r in zip(lengths, runs, strict=True)])
    offsets = np.r_[0, np.cumsum(lengths)]
    result = seg.segment(contact, offsets, seg.SegmentationParams(), np.random.default_rng(0))
    n = int(offsets[-1])
    frames = PlayFrames(
        offsets=offsets,
        state=np.zeros((n, 5), np.float32),
        env_state=np.zeros((n, 8), np.float32),
        action=np.zeros((n, 3), np.float32),
        ranges={key: result.columns[key] for key in result.columns},
    )
    k = result.interactions
    interactions = [
        (
            int(offsets[e]),
            int(lengths[e]),
            int(a) - int(offsets[e]),
            int(b) - int(offsets[e]),
            int(c) - int(offsets[e]),
            int(d) - int(offsets[e]),
        )
        for e, a, b, c, d in zip(k.episode, k.start, k.cs, k.ce, k.end, strict=True)
    ]
    return frames, interactions


def contact_of(n: int, runs: list[tuple[int, int]]) -> np.ndarray:
    c = np.zeros(n, bool)
    for a, b in runs:
        c[a : b + 1] = True
    return c


def reference_plato(interactions, goal_mode: str) -> dict[tuple, Fraction]:
    """Exact P(interaction, tau_i start, tau_- start, goal of tau_i, goal of tau_-) of PLATO's sampler."""
    probabilities: dict[tuple, Fraction] = {}
    for k, (base, length, start, cs, ce, end) in enumerate(interactions):
        p_k = Fraction(1, len(interactions))
        lo, hi = max(cs - S, start), min(ce + S, end)
        int_starts = range(lo, max(hi + 1 - H, lo) + 1)
        pe = min(max(cs - 1 + S, start), hi)
        pre_starts = range(start, max(pe + 1 - H, start) + 1)
        for a in int_starts:
            last = min(a + H - 1, length - 1)
            for b in pre_starts:
                pre_last = min(b + H - 1, length - 1)
                if goal_mode == "paper":
                    goals = [(g, g) for g in range(last, max(end - 1, last) + 1)]
                else:
                    goals = [(last, pre_last)]
                for g, pg in goals:
                    key = (k, base + a, base + b, base + g, base + pg)
                    probabilities[key] = p_k / len(int_starts) / len(pre_starts) / len(goals)
    return probabilities


def reference_windows(lengths: np.ndarray, offsets: np.ndarray, mode: str) -> dict[tuple, Fraction]:
    """Exact P(window start) of the fixed-H sampler: an episode of L > H frames has L - H starts
    (released: episodes ∝ 1 / (L - H); uniform: ∝ L - H); a shorter one is never drawn."""
    n_starts = {e: int(length) - H for e, length in enumerate(lengths) if length > H}
    weights = {e: Fraction(1, n) if mode == "released_code" else Fraction(n) for e, n in n_starts.items()}
    total = sum(weights.values())
    return {(int(offsets[e]) + s,): weights[e] / total / n for e, n in n_starts.items() for s in range(n)}


def frames_of_lengths(lengths: list[int]) -> PlayFrames:
    """Episodes of these lengths (the window sampler reads only the episode bounds)."""
    offsets = np.r_[0, np.cumsum(lengths)]
    n = int(offsets[-1])
    zeros = np.zeros((n, 3), np.float32)
    return PlayFrames(offsets=offsets, state=zeros, env_state=zeros, action=zeros, ranges={})


def assert_fits(counts: Counter, probabilities: dict[tuple, Fraction], draws: int) -> None:
    """Every drawn outcome is possible, and the counts fit the exact probabilities (chi-square)."""
    impossible = set(counts) - set(probabilities)
    assert not impossible, f"outcomes the reference never produces: {sorted(impossible)[:5]}"
    expected = np.array([float(p) * draws for p in probabilities.values()])
    observed = np.array([counts.get(key, 0) for key in probabilities])
    chi2 = float(((observed - expected) ** 2 / expected).sum())
    dof = len(expected) - 1
    assert chi2 < dof + 6 * np.sqrt(2 * dof), f"chi-square {chi2:.0f} for {dof} degrees of freedom"


def test_synthetic_data_covers_the_edge_cases():
    _, interactions = synthetic_frames()
    # back-to-back contacts (start = previous ce), and one that runs to the episode's end (ce = L)
    assert any(start > 0 for _, _, start, *_ in interactions)
    assert any(ce == length for _, length, _, _, ce, _ in interactions)


@pytest.mark.parametrize("goal_mode", ["paper", "released_code"])
def test_interaction_sampler_is_exact(goal_mode):
    frames, interactions = synthetic_frames()
    sampler = InteractionSampler(frames, H, S, S, goal_mode)
    d = sampler.sample(np.random.default_rng(1), DRAWS)
    keys = zip(d.interaction, d.window[:, 0], d.pre_window[:, 0], d.goal, d.pre_goal, strict=True)
    counts = Counter(tuple(int(v) for v in key) for key in keys)
    assert_fits(counts, reference_plato(interactions, goal_mode), DRAWS)


def test_windows_repeat_the_last_frame_past_the_episode_end():
    frames, _ = synthetic_frames()
    d = InteractionSampler(frames, H, S, S, "paper").sample(np.random.default_rng(2), 5000)
    assert (np.diff(d.window, axis=1) >= 0).all() and (np.diff(d.window, axis=1) <= 1).all()
    episode_of = np.searchsorted(frames.offsets, d.window, side="right") - 1
    assert (episode_of == episode_of[:, :1]).all(), "a window crossed an episode boundary"
    assert (d.window[:, -1] == frames.offsets[-1] - 1).any(), "the contact at the dataset's end was never reached"


@pytest.mark.parametrize("mode", ["released_code", "uniform"])
def test_window_sampler_is_exact(mode):
    frames, _ = synthetic_frames()
    d = WindowSampler(frames, H, mode).sample(np.random.default_rng(3), DRAWS)
    assert (d.goal == d.window[:, -1]).all()
    counts = Counter((int(v),) for v in d.window[:, 0])
    assert_fits(counts, reference_windows(frames.episode_lengths, frames.offsets, mode), DRAWS)


@pytest.mark.parametrize("mode", ["released_code", "uniform"])
def test_episodes_without_a_full_window_are_never_drawn(mode, caplog):
    """One of H frames or fewer has no window that stays inside it and ends before its last frame."""
    frames = frames_of_lengths([30, H, 3, H + 1, 25])
    d = WindowSampler(frames, H, mode).sample(np.random.default_rng(5), DRAWS)
    episode_of = np.searchsorted(frames.offsets, d.window, side="right") - 1
    assert (episode_of == episode_of[:, :1]).all() and not np.isin(episode_of, [1, 2]).any()
    counts = Counter((int(v),) for v in d.window[:, 0])
    assert_fits(counts, reference_windows(frames.episode_lengths, frames.offsets, mode), DRAWS)
    assert "2 of 5 episodes (11 frames) have 8 frames or fewer" in caplog.text


def test_a_dataset_without_a_full_window_names_the_fix():
    with pytest.raises(ShortEpisodesError, match="longest has 8 frames.*smaller --policy.horizon"):
        WindowSampler(frames_of_lengths([5, H]), H, "released_code")


def test_a_draw_that_a_few_short_episodes_dominate_is_warned(caplog):
    """Released weighting: one episode of H + 1 frames (1 window of 4,001) gets 1 / (1 + 20/200) of the draws."""
    frames = frames_of_lengths([H + 200] * 20 + [H + 1])
    WindowSampler(frames, H, "uniform")
    assert "of the draws" not in caplog.text
    WindowSampler(frames, H, "released_code")
    assert "1 of 21 episodes (0.0 % of the windows; 9-9 frames long) get 91 % of the draws" in caplog.text


def test_contact_end_moves_goals_inside_a_contact_to_its_end_and_no_other_frame():
    """Written from the rule: frames cs .. ce - 1 of an interaction stand for ce (L - 1 if the contact ends the episode)."""
    frames, interactions = synthetic_frames()
    expected = np.arange(int(frames.offsets[-1]))
    for base, length, _, cs, ce, _ in interactions:
        expected[base + cs : base + ce] = base + min(ce, length - 1)
    mapped = frames.goal_frames("contact_end")
    assert (mapped == expected).all()
    assert (mapped != np.arange(len(mapped))).sum() > 10  # the synthetic contacts hold frames that move
    assert (frames.goal_frames("as_drawn") == np.arange(len(mapped))).all()


def labelled_frames() -> tuple[PlayFrames, list]:
    """The synthetic play with waypoint labels that switch every 3 frames (a stage each), so that
    most contacts hold label switches and some do not."""
    frames, interactions = synthetic_frames()
    frames.action[:, 0] = np.arange(len(frames.action)) // 3
    return frames, interactions


def test_stage_end_moves_goals_inside_a_contact_to_its_last_label_switch():
    """Written from the rule, frame by frame: the run's last in-contact switch f; frames cs .. f - 1 stand for f."""
    frames, interactions = labelled_frames()
    action = frames.action[:, 0]
    expected = np.arange(int(frames.offsets[-1]))
    for base, _, _, cs, ce, _ in interactions:
        switches = [f for f in range(cs, ce) if f == 0 or action[base + f] != action[base + f - 1]]
        if switches:
            expected[base + cs : base + switches[-1]] = base + switches[-1]
    mapped = frames.goal_frames("stage_end")
    assert (mapped == expected).all()
    assert (mapped != np.arange(len(mapped))).sum() > 10
    assert (mapped <= frames.goal_frames("contact_end")).all()  # never past the contact's end


@pytest.mark.parametrize("rule", ["contact_end", "stage_end"])
@pytest.mark.parametrize("goal_mode", ["paper", "released_code"])
def test_mid_contact_goal_changes_the_goals_only(goal_mode, rule):
    """Same draws, the same windows; each goal (both of PLATO's and the windows') is the mapped released one."""
    frames, _ = labelled_frames()
    mapped = frames.goal_frames(rule)
    plain = InteractionSampler(frames, H, S, S, goal_mode).sample(np.random.default_rng(6), 5000)
    moved = InteractionSampler(frames, H, S, S, goal_mode, mid_contact_goal=rule).sample(np.random.default_rng(6), 5000)
    assert (moved.window == plain.window).all() and (moved.pre_window == plain.pre_window).all()
    assert (moved.goal == mapped[plain.goal]).all() and (moved.pre_goal == mapped[plain.pre_goal]).all()
    assert (moved.goal != plain.goal).any()
    plain = WindowSampler(frames, H, "uniform").sample(np.random.default_rng(7), 5000)
    moved = WindowSampler(frames, H, "uniform", mid_contact_goal=rule).sample(np.random.default_rng(7), 5000)
    assert (moved.window == plain.window).all() and (moved.goal == mapped[plain.goal]).all()
    assert (moved.goal != plain.goal).any()


def test_an_unknown_mid_contact_goal_names_the_choices():
    frames, _ = synthetic_frames()
    with pytest.raises(ValueError, match="as_drawn.*contact_end.*stage_end"):
        frames.goal_frames("halfway")


def test_an_off_by_one_sampler_is_caught():
    """The exactness check has teeth: shifting every goal by one frame must fail it."""
    frames, interactions = synthetic_frames()
    d = InteractionSampler(frames, H, S, S, "paper").sample(np.random.default_rng(4), DRAWS)
    shifted = zip(d.interaction, d.window[:, 0], d.pre_window[:, 0], d.goal + 1, d.pre_goal + 1, strict=True)
    counts = Counter(tuple(int(v) for v in key) for key in shifted)
    with pytest.raises(AssertionError):
        assert_fits(counts, reference_plato(interactions, "paper"), DRAWS)


def test_unsegmented_dataset_names_plato_segment(tmp_path):
    features = {OBS_ENV_STATE: {"dtype": "float32", "shape": (8,)}}
    with pytest.raises(NotSegmentedError, match="plato-segment"):
        PlayFrames.from_root(tmp_path, features, "local/raw")
    assert set(SEGMENTATION_COLUMNS) - set(features)

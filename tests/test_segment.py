"""Segmentation transform: the pure core on hand-made sequences, then ``plato-segment`` end to end."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from plato_lerobot.datasets import segment as seg
from plato_lerobot.features import (
    ACTION,
    CONTACT,
    CONTACT_SMOOTHED,
    GOAL_END,
    INTERACTION_END,
    INTERACTION_INDEX,
    INTERACTION_START,
    OBS_ENV_STATE,
    OBS_GOAL,
    OBS_STATE,
    PHASE,
    PHASE_INTERACTION,
    PHASE_POST_INTERACTION,
    PHASE_PRE_INTERACTION,
    PHASE_UNASSIGNED,
    PRE_START,
    SEGMENTATION_COLUMNS,
    scalar_feature,
    vector_feature,
)

PARAMS = seg.SegmentationParams()
ENV_NAMES = ["x", "y", "vx", "vy", "angle", "angular_velocity", "width", "height"]


def contact_from_runs(n: int, runs: list[tuple[int, int]]) -> np.ndarray:
    """Boolean sequence of length ``n`` with raw contact on each inclusive ``[a, b]``."""
    contact = np.zeros(n, dtype=bool)
    for a, b in runs:
        contact[a : b + 1] = True
    return contact


def tuples(contact: np.ndarray, offsets=None, params: seg.SegmentationParams = PARAMS) -> list[tuple]:
    """Kept interaction tuples ``(start, cs, ce, end)`` as plain ints."""
    offsets = np.array([0, len(contact)]) if offsets is None else np.asarray(offsets)
    result = seg.segment(contact, offsets, params, np.random.default_rng(0))
    k = result.interactions
    return [tuple(int(v) for v in row) for row in zip(k.start, k.cs, k.ce, k.end, strict=True)]


def reference_tuples(contact: np.ndarray, offsets: np.ndarray, params: seg.SegmentationParams) -> list[tuple]:
    """Spec §5.1 written the slow, obvious way (per episode, per frame) as an oracle."""
    result = []
    for e in range(len(offsets) - 1):
        c = contact[offsets[e] : offsets[e + 1]]
        n = len(c)
        m = [any(c[max(0, t - params.dilate_before) : t + params.dilate_after + 1]) for t in range(n)]
        runs, t = [], 0
        while t < n:
            if m[t]:
                s = t
                while t < n and m[t]:
                    t += 1
                runs.append((s, t))
            else:
                t += 1
        for k, (cs, ce) in enumerate(runs):
            start = runs[k - 1][1] if k > 0 else 0
            end = runs[k + 1][0] if k + 1 < len(runs) else n
            if ce - cs <= params.max_interaction_length:
                result.append(tuple(int(offsets[e] + v) for v in (start, cs, ce, end)))
    return result


# --- smoothing and runs ------------------------------------------------------------------


def test_raw_run_dilates_to_a_minus_2_b_plus_3():
    assert tuples(contact_from_runs(50, [(20, 24)])) == [(0, 18, 28, 50)]  # [18, 27] inclusive


def test_gap_of_5_is_bridged_gap_of_6_is_not():
    assert tuples(contact_from_runs(60, [(10, 12), (18, 20)])) == [(0, 8, 24, 60)]  # 13..17: 5 off
    assert tuples(contact_from_runs(60, [(10, 12), (19, 21)])) == [(0, 8, 16, 17), (16, 17, 25, 60)]


def test_truncation_at_episode_ends():
    n = 30
    assert tuples(contact_from_runs(n, [(0, 0)])) == [(0, 0, 4, n)]
    assert tuples(contact_from_runs(n, [(n - 1, n - 1)])) == [(0, n - 3, n, n)]  # ends in contact: ce = N
    both = tuples(contact_from_runs(n, [(0, 0), (n - 1, n - 1)]))
    assert both == [(0, 0, 4, n - 3), (4, n - 3, n, n)]


def test_runs_never_cross_episodes():
    contact = contact_from_runs(40, [(19, 19), (20, 20)])  # last frame of ep 0, first of ep 1
    assert tuples(contact, offsets=[0, 20, 40]) == [(0, 17, 20, 20), (20, 20, 24, 40)]


def test_smooth_contact_window_is_a_parameter():
    contact = contact_from_runs(20, [(10, 10)])
    smoothed = seg.smooth_contact(contact, np.array([0, 20]), before=1, after=0)
    assert np.flatnonzero(smoothed).tolist() == [10, 11]


@pytest.mark.parametrize("raw_length, kept", [(75, True), (76, False)])
def test_long_runs_dropped_exactly_above_the_limit(raw_length, kept):
    contact = contact_from_runs(200, [(50, 50 + raw_length - 1)])  # smoothed length raw + 5
    assert len(tuples(contact)) == int(kept)


def test_phase_around_a_dropped_run():
    # kept A, dropped D (smoothed 81 steps), kept B, then a dropped run after the last kept one.
    n = 400
    contact = contact_from_runs(n, [(10, 14), (40, 115), (140, 144), (250, 330)])
    result = seg.segment(contact, np.array([0, n]), PARAMS, np.random.default_rng(0))
    assert [(int(s), int(e)) for s, e in zip(result.runs.cs, result.runs.ce, strict=True)] == [
        (8, 18), (38, 119), (138, 148), (248, 334)
    ]
    assert result.kept_mask.tolist() == [True, False, True, False]
    phase = result.columns[PHASE]
    expected = np.full(n, PHASE_UNASSIGNED)
    expected[0:8] = PHASE_PRE_INTERACTION
    expected[8:18] = PHASE_INTERACTION  # A; its post [18, 38) is the dropped run's pre: unassigned
    expected[119:138] = PHASE_PRE_INTERACTION  # B's pre starts at the dropped run's ce
    expected[138:148] = PHASE_INTERACTION
    expected[148:] = PHASE_POST_INTERACTION  # includes the dropped run after the last kept one
    np.testing.assert_array_equal(phase, expected)
    index = result.columns[INTERACTION_INDEX]
    assert set(index[0:18]) == {0} and set(index[119:148]) == {1}
    assert set(index[18:119]) == {-1} and set(index[148:]) == {-1}
    np.testing.assert_array_equal(result.columns[PRE_START][119:148], 119)
    np.testing.assert_array_equal(result.columns[GOAL_END][0:18], 38)  # next run's cs, dropped or not


def test_episode_without_interaction_is_all_post():
    result = seg.segment(np.zeros(10, dtype=bool), np.array([0, 10]), PARAMS, np.random.default_rng(0))
    np.testing.assert_array_equal(result.columns[PHASE], PHASE_POST_INTERACTION)
    np.testing.assert_array_equal(result.goal_index, 9)
    for key in (INTERACTION_INDEX, INTERACTION_START, INTERACTION_END, PRE_START, GOAL_END):
        np.testing.assert_array_equal(result.columns[key], -1)


def random_play(rng: np.random.Generator, n_episodes: int = 12) -> tuple[np.ndarray, np.ndarray]:
    """Random raw contact: bursts of varied length and gaps, in episodes of varied length."""
    lengths = rng.integers(1, 300, size=n_episodes)
    offsets = np.concatenate([[0], np.cumsum(lengths)])
    contact = np.zeros(offsets[-1], dtype=bool)
    t = 0
    while t < len(contact):
        gap, burst = rng.geometric(1 / 12), rng.geometric(1 / rng.choice([3, 20, 90]))
        contact[t + gap : t + gap + burst] = True
        t += gap + burst
    return contact, offsets


@pytest.mark.parametrize("seed", range(8))
def test_columns_consistent_and_match_reference(seed):
    rng = np.random.default_rng(seed)
    contact, offsets = random_play(rng)
    params = seg.SegmentationParams(max_interaction_length=int(rng.choice([20, 80])))
    result = seg.segment(contact, offsets, params, rng)
    assert tuples(contact, offsets, params) == reference_tuples(contact, offsets, params)

    c = result.columns
    episode = seg.episode_ids(offsets)
    frame = np.arange(len(contact)) - offsets[:-1][episode]
    n_frames = np.diff(offsets)[episode]
    index, phase = c[INTERACTION_INDEX], c[PHASE]
    start, cs, ce, end = c[PRE_START], c[INTERACTION_START], c[INTERACTION_END], c[GOAL_END]
    owned = index >= 0

    assert set(np.unique(phase)) <= {PHASE_UNASSIGNED, PHASE_PRE_INTERACTION, PHASE_INTERACTION, PHASE_POST_INTERACTION}
    np.testing.assert_array_equal(owned, np.isin(phase, [PHASE_PRE_INTERACTION, PHASE_INTERACTION]))
    for key in (PRE_START, INTERACTION_START, INTERACTION_END, GOAL_END):
        np.testing.assert_array_equal(c[key] >= 0, owned)
    np.testing.assert_array_equal(phase == PHASE_INTERACTION, owned & (cs <= frame) & (frame < ce))
    np.testing.assert_array_equal(phase == PHASE_PRE_INTERACTION, owned & (start <= frame) & (frame < cs))
    assert np.all(((start <= cs) & (cs < ce) & (ce <= end) & (end <= n_frames))[owned])
    np.testing.assert_array_equal(c[CONTACT_SMOOTHED][phase == PHASE_INTERACTION], True)
    # every frame of an interaction names the same ranges; ids run 0..K-1 in frame order
    k = len(result.interactions)
    assert np.array_equal(np.unique(index[owned]), np.arange(k))
    assert np.all(np.diff(index[owned]) >= 0)
    for key in (PRE_START, INTERACTION_START, INTERACTION_END, GOAL_END):
        per_interaction = np.zeros(k, dtype=np.int64)
        per_interaction[index[owned]] = c[key][owned]
        np.testing.assert_array_equal(per_interaction[index[owned]], c[key][owned])
    # phase 2 exactly from the episode's last kept ce on (whole episode if it has none)
    last_ce = np.zeros(len(offsets) - 1, dtype=np.int64)
    for row in reference_tuples(contact, offsets, params):
        e = episode[row[1]]
        last_ce[e] = row[2] - offsets[e]
    np.testing.assert_array_equal(phase == PHASE_POST_INTERACTION, frame >= last_ce[episode])
    # goals: inside the post-interaction of the frame's interaction, else the episode's last frame
    goal_frame = result.goal_index - offsets[:-1][episode]
    assert np.all(seg.episode_ids(offsets)[result.goal_index] == episode)
    has_post = owned & (end > ce)
    assert np.all(((goal_frame >= ce) & (goal_frame < end))[has_post])
    np.testing.assert_array_equal(goal_frame[~has_post], n_frames[~has_post] - 1)


def test_goal_sampling_is_seeded():
    contact, offsets = random_play(np.random.default_rng(3))

    def goals(seed, per_interaction=False):
        rng = np.random.default_rng(seed)
        return seg.segment(contact, offsets, PARAMS, rng, goal_per_interaction=per_interaction).goal_index

    np.testing.assert_array_equal(goals(1), goals(1))
    assert not np.array_equal(goals(1), goals(2))
    shared = seg.segment(contact, offsets, PARAMS, np.random.default_rng(1), goal_per_interaction=True)
    index = shared.columns[INTERACTION_INDEX]
    for k in np.unique(index[index >= 0])[:20]:
        assert len(np.unique(shared.goal_index[index == k])) == 1


# --- false contacts and motion -----------------------------------------------------------


@pytest.mark.parametrize("percent", [4, 8, 12, 50])
def test_false_contact_fraction(percent):
    rng = np.random.default_rng(percent)
    lengths = np.full(40, 400)
    offsets = np.concatenate([[0], np.cumsum(lengths)])
    contact = np.zeros(offsets[-1], dtype=bool)
    for e in range(len(lengths)):  # three real interactions per episode, lots of free space
        for a in (50, 150, 300):
            contact[offsets[e] + a : offsets[e] + a + rng.integers(3, 30)] = True
    n_true = len(seg.segment(contact, offsets, PARAMS, rng).interactions)

    noisy, injected = seg.inject_false_contacts(contact, offsets, percent, PARAMS, rng)
    assert np.all(noisy[contact])  # only adds contact
    assert injected == round(percent * n_true / (100 - percent))
    result = seg.segment(noisy, offsets, PARAMS, rng)
    k = result.interactions
    assert len(k) == n_true + injected  # no false run merged with anything
    raw_count = np.concatenate([[0], np.cumsum(contact)])
    assert int((raw_count[k.ce] == raw_count[k.cs]).sum()) == injected  # false = no real raw contact
    assert abs(injected / len(k) - percent / 100) < 0.5 / len(k) + 1e-9


def test_false_contact_zero_is_identity():
    contact, offsets = random_play(np.random.default_rng(0))
    noisy, injected = seg.inject_false_contacts(contact, offsets, 0, PARAMS, np.random.default_rng(0))
    assert injected == 0 and np.array_equal(noisy, contact)


def test_motion_contact_from_velocity_and_from_pose():
    n = 60
    state = np.zeros((n, len(ENV_NAMES)), dtype=np.float32)
    state[20:30, 2] = 5.0  # vx
    state[:, 0] = np.cumsum(state[:, 2]) * 0.1  # x integrates vx at 10 Hz
    offsets = np.array([0, n])
    moving = seg.motion_contact(state, offsets, threshold=1.0, names=ENV_NAMES)
    assert np.flatnonzero(moving).tolist() == list(range(20, 30))
    no_velocity = [name if name not in ("vx", "vy") else f"u{name}" for name in ENV_NAMES]
    by_pose = seg.motion_contact(state, offsets, threshold=1.0, names=no_velocity, fps=10)
    assert np.flatnonzero(by_pose).tolist() == list(range(20, 30))
    assert tuples(moving) == [(0, 18, 33, 60)]


def test_no_interaction_error_has_statistics():
    n = 300
    contact = contact_from_runs(n, [(10, 200)])
    result = seg.segment(contact, np.array([0, n]), PARAMS, np.random.default_rng(0))
    with pytest.raises(seg.SegmentationError) as error:
        seg.check_interactions(result, np.array([0, n]), PARAMS)
    message = str(error.value)
    for fact in ("300 frames", "1 episodes", "runs found: 1", "dropped as too long: 1", "limit 80"):
        assert fact in message, message

"""Segmentation transform: the pure core on hand-made sequences, then ``plato-segment`` end to end."""

from __future__ import annotations

import contextlib
import io
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from lerobot.datasets import LeRobotDataset, recompute_stats, split_dataset

from plato_lerobot.datasets import segment as seg, segment_io, segment_report
from plato_lerobot.datasets.lock import writer_lock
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
    segmentation_features,
    vector_feature,
)
from plato_lerobot.scripts import plato_segment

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
    """docs/reference.md's 'Segmentation' written the slow, obvious way (per episode, per frame)."""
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
        (8, 18),
        (38, 119),
        (138, 148),
        (248, 334),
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


def test_no_interaction_error_has_statistics():
    n = 300
    contact = contact_from_runs(n, [(10, 200)])
    result = seg.segment(contact, np.array([0, n]), PARAMS, np.random.default_rng(0))
    with pytest.raises(seg.SegmentationError) as error:
        seg.check_interactions(result, np.array([0, n]), PARAMS)
    message = str(error.value)
    for fact in ("300 frames", "1 episodes", "runs found: 1", "dropped as too long: 1", "limit 80"):
        assert fact in message, message


# --- plato-segment end to end on LeRobotDatasets -----------------------------------------

RAW_FEATURES = {
    OBS_STATE: vector_feature(["x", "y", "vx", "vy", "grab"]),
    OBS_ENV_STATE: vector_feature(ENV_NAMES),
    ACTION: vector_feature(["x", "y", "grab"]),
    CONTACT: scalar_feature("bool"),
}
# Raw contact runs per episode: a normal one, one dropped as too long (81 smoothed steps) between
# two kept ones, and one ending in contact.
EPISODES = [
    (60, [(10, 14), (30, 33)]),
    (160, [(5, 8), (30, 105), (130, 134)]),
    (40, [(20, 39)]),
]


def write_raw_dataset(root: Path, repo_id: str, episodes=EPISODES, features=RAW_FEATURES, video: bool = False):
    """A tiny raw play LeRobotDataset; object velocity is non-zero exactly where contact is on."""
    features = dict(features)
    if video:
        # 32 x 32: LeRobot's video encoder dies of SIGFPE on 16 x 16 frames
        features["observation.image"] = {
            "dtype": "video",
            "shape": (32, 32, 3),
            "names": ["height", "width", "channel"],
        }
    rng = np.random.default_rng(0)
    dataset = LeRobotDataset.create(repo_id, fps=10, features=features, root=root, use_videos=video)
    try:
        for length, runs in episodes:
            contact = contact_from_runs(length, runs)
            for t in range(length):
                env_state = rng.standard_normal(len(ENV_NAMES)).astype(np.float32)
                env_state[2:4] = [30.0, 0.0] if contact[t] else [0.0, 0.0]  # px/s, a push
                frame = {
                    OBS_STATE: rng.standard_normal(5).astype(np.float32),
                    OBS_ENV_STATE: env_state,
                    ACTION: rng.standard_normal(3).astype(np.float32),
                    "task": "push_left" if t < length // 2 else "lift",
                }
                if CONTACT in features:
                    frame[CONTACT] = contact[t : t + 1]
                if video:
                    frame["observation.image"] = rng.integers(0, 255, (32, 32, 3), dtype=np.uint8)
                dataset.add_frame(frame)
            dataset.save_episode()
    finally:
        dataset.finalize()
    return np.concatenate([contact_from_runs(n, runs) for n, runs in episodes])


def tree_digest(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def run_cli(*args) -> str:
    """``plato-segment ARGS`` in-process; returns what it printed."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        plato_segment.main([str(arg) for arg in args])
    return out.getvalue()


@pytest.fixture(scope="module")
def segmented(tmp_path_factory):
    """Raw dataset -> ``plato-segment`` once for the module; the tests below inspect the result."""
    tmp = tmp_path_factory.mktemp("segment")
    raw_root, out_root = tmp / "raw", tmp / "out"
    contact = write_raw_dataset(raw_root, "local/raw")
    before = tree_digest(raw_root)
    plot = tmp / "timeline.png"
    printed = run_cli(
        "--input", raw_root, "--input-repo-id", "local/raw", "--output", out_root, "--seed", 3,
        "--plot-timeline", 1, "--plot-path", plot,
    )  # fmt: skip
    return {"raw": raw_root, "out": out_root, "contact": contact, "before": before, "plot": plot, "printed": printed}


def test_end_to_end_columns_match_the_core(segmented):

    out = LeRobotDataset("local/raw_segmented", root=segmented["out"])
    raw = LeRobotDataset("local/raw", root=segmented["raw"])
    assert tree_digest(segmented["raw"]) == segmented["before"]  # the input is never modified
    for key, info in segmentation_features().items():
        assert out.meta.features[key]["dtype"] == info["dtype"]
    assert out.meta.features[OBS_GOAL]["names"] == ENV_NAMES

    offsets = np.array([0, 60, 220, 260])
    expected = seg.segment(segmented["contact"], offsets, PARAMS, np.random.default_rng(3))
    assert len(expected.interactions) == 5  # the over-long run of episode 1 is dropped
    for key in SEGMENTATION_COLUMNS:
        np.testing.assert_array_equal(segment_io.arrow_column(out, key), expected.columns[key], err_msg=key)
    env_state = segment_io.arrow_column(raw, OBS_ENV_STATE)
    np.testing.assert_array_equal(segment_io.arrow_column(out, OBS_GOAL), env_state[expected.goal_index])
    for key in raw.meta.features:  # every input column survives unchanged
        if key in raw.hf_dataset.column_names:
            np.testing.assert_array_equal(
                segment_io.arrow_column(out, key), segment_io.arrow_column(raw, key), err_msg=key
            )

    item = out[70]  # episode 1, frame 10: inside its first interaction
    assert item[PHASE].item() == PHASE_INTERACTION and item[INTERACTION_INDEX].item() == 2
    assert item[OBS_GOAL].shape == (len(ENV_NAMES),)
    assert sum(1 for _ in out) == 260


def test_end_to_end_stats_cover_every_column(segmented, tmp_path):

    stats = json.loads((segmented["out"] / "meta" / "stats.json").read_text())
    out = LeRobotDataset("local/raw_segmented", root=segmented["out"])
    for key in (*SEGMENTATION_COLUMNS, OBS_GOAL):
        values = segment_io.arrow_column(out, key).astype(np.float64).reshape(260, -1)
        np.testing.assert_allclose(stats[key]["min"], values.min(0), err_msg=key)
        np.testing.assert_allclose(stats[key]["max"], values.max(0), err_msg=key)
        np.testing.assert_allclose(stats[key]["mean"], values.mean(0), rtol=1e-6, err_msg=key)
        np.testing.assert_allclose(stats[key]["std"], values.std(0), rtol=1e-5, atol=1e-7, err_msg=key)
        assert stats[key]["count"] == [260]

    # LeRobot's own recompute_stats (on a copy) agrees on every statistic, quantiles included.
    copy = tmp_path / "copy"
    shutil.copytree(segmented["out"], copy)
    recomputed = recompute_stats(LeRobotDataset("local/copy", root=copy)).meta.stats
    for key in (*SEGMENTATION_COLUMNS, OBS_GOAL):
        for stat, value in recomputed[key].items():
            np.testing.assert_allclose(stats[key][stat], value, rtol=1e-6, atol=1e-9, err_msg=f"{key}/{stat}")

    # The per-episode stats in meta/episodes let LeRobot's split rebuild stats for the new columns.
    part = split_dataset(out, {"tail": [1, 2]}, output_dir=tmp_path / "split")["tail"]
    phase = segment_io.arrow_column(out, PHASE)[60:]
    assert part.meta.stats[PHASE]["count"].tolist() == [200]
    np.testing.assert_allclose(part.meta.stats[PHASE]["mean"], [phase.mean()])


def test_end_to_end_summary_and_plot(segmented):
    printed = segmented["printed"]
    assert "6 smoothed runs, 1 dropped as longer than 80 steps -> 5 interactions" in printed
    assert "interactions per episode: mean 1.67, min 1, max 2" in printed
    assert "frames in interaction" in printed and "throughput: transform" in printed
    assert "timeline of episode 1" in printed
    assert segmented["plot"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_summary_text():
    contact, offsets = random_play(np.random.default_rng(0))
    result = seg.segment(contact, offsets, PARAMS, np.random.default_rng(0))
    text = segment_report.summary(result, offsets, PARAMS, n_false=2)
    for fact in ("interactions per episode", "frames in interaction", "length histogram", "2 of them injected"):
        assert fact in text


def test_summary_counts_each_primitives_interactions_and_their_lengths():
    contact = np.zeros(120, dtype=bool)
    contact[[*range(5, 9), *range(40, 46), *range(80, 86)]] = True  # runs of 4, 6 and 6 frames, far apart
    task = np.array(["push"] * 30 + ["tip"] * 90, dtype=object)
    offsets = np.array([0, 120])
    result = seg.segment(contact, offsets, PARAMS, np.random.default_rng(0))
    text = segment_report.summary(result, offsets, PARAMS, n_false=0, task=task)
    assert "  tip                        2 (66.7%); length median 11, 90th percentile 11 steps" in text, (
        text
    )  # smoothed
    assert "  push                       1 (33.3%); length median 9" in text, text


def test_resegmenting_replaces_the_columns(segmented, tmp_path):
    printed = run_cli(
        "--input", segmented["out"], "--input-repo-id", "local/raw_segmented", "--output", tmp_path / "again",
        "--max-interaction-length", 100, "--false-contact", 25,
    )  # fmt: skip
    assert "(2 of them injected false contacts)" in printed
    again = LeRobotDataset("local/raw_segmented_segmented", root=tmp_path / "again")
    index = segment_io.arrow_column(again, INTERACTION_INDEX)
    assert index.max() + 1 == 8  # 6 real (the long run is kept at 100) + 2 false: 25 %
    np.testing.assert_array_equal(
        segment_io.arrow_column(again, CONTACT), segmented["contact"]
    )  # recorded contact kept


def test_missing_contact_names_the_flag_and_from_motion_needs_a_world(tmp_path, capsys):
    features = {k: v for k, v in RAW_FEATURES.items() if k != CONTACT}
    write_raw_dataset(tmp_path / "raw", "local/nocontact", features=features)
    with pytest.raises(SystemExit) as error:
        run_cli("--input", tmp_path / "raw", "--output", tmp_path / "out")
    assert error.value.code == 2 and "--from-motion" in capsys.readouterr().err
    with pytest.raises(SystemExit) as error:  # no robot_type: no geometry to read contact from
        run_cli("--input", tmp_path / "raw", "--output", tmp_path / "out", "--from-motion")
    assert error.value.code == 2 and "robot_type None" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_from_motion_agrees_with_contact_on_recorded_play(block2d_play, tmp_path):
    """Recorded Block2D play segmented without its contact column finds the same interaction frames."""
    run_cli("--input", block2d_play["raw"], "--output", tmp_path / "tracked", "--from-motion")
    tracked = segment_io.arrow_column(LeRobotDataset("local/raw_segmented", root=tmp_path / "tracked"), PHASE) == 1
    contact = segment_io.arrow_column(LeRobotDataset("local/segmented", root=block2d_play["segmented"]), PHASE) == 1
    assert (tracked & contact).sum() / (tracked | contact).sum() > 0.8
    with pytest.raises(SystemExit):  # an existing output is only replaced on request
        run_cli("--input", block2d_play["raw"], "--output", tmp_path / "tracked", "--from-motion")


def test_tracker_noise_lands_on_the_object_position_only(block2d_play, tmp_path):
    run_cli("--input", block2d_play["raw"], "--output", tmp_path / "noisy", "--object-noise-std", "5")
    raw = LeRobotDataset("local/raw", root=block2d_play["raw"])
    noisy = LeRobotDataset("local/raw_segmented", root=tmp_path / "noisy")
    error = segment_io.arrow_column(noisy, OBS_ENV_STATE) - segment_io.arrow_column(raw, OBS_ENV_STATE)
    np.testing.assert_allclose(error[:, :2].std(axis=0), 5.0, rtol=0.1)  # x, y
    assert np.all(error[:, 2:] == 0)  # velocities, angle and size as recorded
    np.testing.assert_array_equal(segment_io.arrow_column(noisy, CONTACT), segment_io.arrow_column(raw, CONTACT))
    state = segment_io.arrow_column(noisy, OBS_ENV_STATE)
    np.testing.assert_allclose(noisy.meta.stats[OBS_ENV_STATE]["mean"], state.mean(axis=0), rtol=1e-4, atol=1e-4)
    assert {tuple(goal) for goal in segment_io.arrow_column(noisy, OBS_GOAL)} <= {
        tuple(row) for row in state
    }  # goals seen


def test_no_interaction_is_a_clear_error(tmp_path, capsys):
    write_raw_dataset(tmp_path / "raw", "local/idle", episodes=[(30, []), (20, [])])
    with pytest.raises(SystemExit) as error:
        run_cli("--input", tmp_path / "raw", "--output", tmp_path / "out")
    message = capsys.readouterr().err
    assert error.value.code == 2
    assert "no interaction found in 50 frames, 2 episodes" in message and "runs found: 0" in message


def test_videos_survive(tmp_path):
    write_raw_dataset(tmp_path / "video_play", "local/video_play", episodes=EPISODES[:1], video=True)
    run_cli("--input", tmp_path / "video_play")  # default output: $HF_LEROBOT_HOME/<repo id>_segmented
    out = LeRobotDataset("local/video_play_segmented")
    assert out.meta.video_keys == ["observation.image"]
    item = out[12]
    assert item["observation.image"].shape == (3, 32, 32) and item[PHASE].item() == PHASE_INTERACTION


# --- where plato-segment may write: never into, around or over the input, never over other files ----


@pytest.fixture(scope="module")
def raw_play(tmp_path_factory) -> Path:
    """One raw dataset for the refusal tests below; refusals happen before it is even loaded."""
    root = tmp_path_factory.mktemp("raw_play") / "raw"
    write_raw_dataset(root, "local/raw", episodes=EPISODES[:1])
    return root


def refused(capsys, *args) -> str:
    """Run ``plato-segment ARGS``, expect the usage-error exit, return its message."""
    with pytest.raises(SystemExit) as error:
        run_cli(*args)
    assert error.value.code == 2
    return capsys.readouterr().err


def test_output_equal_to_the_input_is_refused_also_through_a_symlink(raw_play, tmp_path, capsys):
    before = tree_digest(raw_play)
    assert "is the input dataset" in refused(capsys, "--input", raw_play, "--output", raw_play, "--overwrite")
    alias = tmp_path / "alias"
    alias.symlink_to(raw_play, target_is_directory=True)
    assert "is the input dataset" in refused(capsys, "--input", alias, "--output", raw_play, "--overwrite")
    assert tree_digest(raw_play) == before


def test_a_dataset_being_written_is_neither_read_nor_replaced(raw_play, tmp_path, capsys):
    """One writer per root: a recording in progress is not segmented, an output in use is not replaced."""
    output = tmp_path / "out"
    with writer_lock(raw_play):
        message = refused(capsys, "--input", raw_play, "--output", output)
    assert f"{raw_play.resolve()} is being written by another process (PID " in message and not output.exists()
    with writer_lock(output):
        assert "is being written by another process" in refused(capsys, "--input", raw_play, "--output", output)
    run_cli("--input", raw_play, "--output", output)  # both released
    assert (output / "meta" / "info.json").exists()


def test_output_inside_the_input_is_refused(raw_play, capsys):
    before = tree_digest(raw_play)
    message = refused(capsys, "--input", raw_play, "--output", raw_play / "segmented")
    assert "lies inside the input dataset" in message
    assert tree_digest(raw_play) == before and not (raw_play / "segmented").exists()


def test_output_containing_the_input_is_refused_even_with_overwrite(raw_play, tmp_path, capsys):
    outer = tmp_path / "outer"
    shutil.copytree(raw_play, outer / "raw")
    before = tree_digest(outer)
    message = refused(capsys, "--input", outer / "raw", "--output", outer, "--overwrite")
    assert "lies inside --output" in message and "would replace" in message
    assert tree_digest(outer) == before


def test_overwrite_refuses_a_folder_that_is_not_a_dataset(raw_play, tmp_path, capsys):
    mine = tmp_path / "mine"
    (mine / "meta").mkdir(parents=True)  # a meta/ folder alone does not make a dataset
    (mine / "thesis.tex").write_text("precious")
    message = refused(capsys, "--input", raw_play, "--output", mine, "--overwrite")
    assert "not a LeRobotDataset (no meta/info.json)" in message and "meta, thesis.tex" in message
    assert (mine / "thesis.tex").read_text() == "precious"

    a_file = tmp_path / "notes.txt"
    a_file.write_text("mine")
    assert "is a file" in refused(capsys, "--input", raw_play, "--output", a_file, "--overwrite")
    assert a_file.read_text() == "mine"


def test_overwrite_replaces_an_empty_folder_and_a_dataset(raw_play, tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    assert "an empty folder); pass --overwrite" in refused(capsys, "--input", raw_play, "--output", empty)
    run_cli("--input", raw_play, "--output", empty, "--overwrite")
    assert LeRobotDataset("local/raw_segmented", root=empty).meta.total_frames == EPISODES[0][0]
    assert "a LeRobotDataset); pass --overwrite" in refused(capsys, "--input", raw_play, "--output", empty)
    run_cli("--input", raw_play, "--output", empty, "--overwrite", "--seed", 1)
    assert (empty / "meta" / "info.json").is_file()


# --- nothing to load: checked on disk, before LeRobot would turn it into a Hub download ---------


def test_missing_or_non_dataset_inputs_are_named(raw_play, tmp_path, capsys):
    out = tmp_path / "out"
    message = refused(capsys, "--input", tmp_path / "nope", "--output", out)
    assert "does not exist" in message and "OfflineMode" not in message
    (tmp_path / "a_file").write_text("x")
    assert "is a file" in refused(capsys, "--input", tmp_path / "a_file", "--output", out)
    (tmp_path / "empty").mkdir()
    assert "has no meta/info.json" in refused(capsys, "--input", tmp_path / "empty", "--output", out)
    shutil.copytree(raw_play, tmp_path / "outer" / "raw")
    message = refused(capsys, "--input", tmp_path / "outer", "--output", out)
    assert f"did you mean {tmp_path / 'outer' / 'raw'}?" in message
    assert not out.exists()


def test_a_hub_id_without_a_local_copy_offline_is_named(capsys):
    message = refused(capsys, "--input-repo-id", "someone/not_downloaded")
    assert "no local copy" in message and "HF_HUB_OFFLINE" in message and "--input DIR" in message


def test_a_dataset_without_episodes_is_refused(tmp_path, capsys):
    empty = LeRobotDataset.create("local/none", fps=10, features=RAW_FEATURES, root=tmp_path / "none")
    empty.finalize()
    assert "holds no episodes" in refused(capsys, "--input", tmp_path / "none", "--output", tmp_path / "out")


def test_a_dataset_without_stats_is_refused_and_lerobots_recompute_fixes_it(raw_play, tmp_path, capsys):
    root = tmp_path / "nostats"
    shutil.copytree(raw_play, root)
    (root / "meta" / "stats.json").unlink()
    message = refused(capsys, "--input", root, "--output", tmp_path / "out")
    assert "no meta/stats.json" in message and "recompute_stats" in message
    command = message[message.index("lerobot-edit-dataset") : message.index(" (or ")].split()
    result = subprocess.run([str(Path(sys.executable).parent / command[0]), *command[1:]],
                            capture_output=True, text=True, timeout=300)  # fmt: skip
    assert result.returncode == 0, result.stderr[-2000:]
    run_cli("--input", root, "--output", tmp_path / "out")  # the command the message names is enough
    stats = json.loads((tmp_path / "out" / "meta" / "stats.json").read_text())
    assert {OBS_STATE, ACTION, PHASE} <= set(stats)


@pytest.mark.parametrize("flag", ["--dilate-before", "--dilate-after"])
def test_negative_dilation_is_refused(raw_play, tmp_path, capsys, flag):
    message = refused(capsys, "--input", raw_play, "--output", tmp_path / "out", flag, -1)
    assert "must be >= 0" in message


def interaction_rows(root: Path, repo_id: str) -> dict[str, np.ndarray]:
    """PLATO's interaction table (one row per interaction the sampler draws from) of a segmented dataset."""
    from lerobot.datasets import LeRobotDatasetMetadata

    from plato_lerobot.policies.common.sampler import PlayFrames, interaction_table

    return interaction_table(PlayFrames.from_root(root, LeRobotDatasetMetadata(repo_id, root=root).features, repo_id))


def interaction_count(root: Path, repo_id: str) -> int:
    return len(interaction_rows(root, repo_id)["episode"])


def test_interactions_survive_lerobots_merge_and_delete(segmented, tmp_path):
    """Both sources number their interactions 0..K-1 and LeRobot's merge keeps the values: keyed
    by id alone the sampler saw K instead of 2K (25 interactions became 13 in a real merge)."""
    from lerobot.datasets.dataset_tools import delete_episodes, merge_datasets

    other_raw, other = tmp_path / "raw2", tmp_path / "seg2"
    write_raw_dataset(other_raw, "local/raw2", episodes=[*EPISODES, (50, [(5, 9), (25, 29)])])
    run_cli("--input", other_raw, "--input-repo-id", "local/raw2", "--output", other, "--seed", 4)
    counts = [
        interaction_count(segmented["out"], "local/raw_segmented"),
        interaction_count(other, "local/raw2_segmented"),
    ]
    assert counts[0] >= 4 and counts[1] == counts[0] + 2

    merged = tmp_path / "merged"
    sources = [
        LeRobotDataset("local/raw_segmented", root=segmented["out"]),
        LeRobotDataset("local/raw2_segmented", root=other),
    ]
    merge_datasets(sources, output_repo_id="local/merged", output_dir=merged)
    rows = interaction_rows(merged, "local/merged")
    assert len(rows["episode"]) == sum(counts)
    assert len({(e, cs) for e, cs in zip(rows["episode"], rows["cs"], strict=True)}) == sum(counts)

    # delete (and split, which shares its code) keep the values too: the sampler counts what is left
    kept = tmp_path / "kept"
    delete_episodes(LeRobotDataset("local/merged", root=merged), [0], output_dir=kept, repo_id="local/kept")
    assert interaction_count(kept, "local/kept") == sum(counts) - int(np.sum(rows["episode"] == 0))

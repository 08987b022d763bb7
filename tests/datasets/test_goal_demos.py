"""``plato-record --source goal-demos``: the evaluation's own goal demos as a LeRobotDataset."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from lerobot.datasets.lerobot_dataset import LeRobotDataset

import plato_lerobot  # noqa: F401  (registers plato/Block2D-v0)
from plato_lerobot import features as F
from plato_lerobot.scripts import plato_record
from plato_lerobot.worlds.block2d.env import TASKS


def test_goal_demo_episodes_cover_every_task_and_replay_to_success(tmp_path):
    root = tmp_path / "demos"
    plato_record.main(
        [
            "--world",
            "block2d",
            "--source",
            "goal-demos",
            "--episodes",
            str(len(TASKS)),
            "--root",
            str(root),
            "--repo-id",
            "local/demos",
            "--seed",
            "5",
        ]
    )
    dataset = LeRobotDataset("local/demos", root=root)
    columns = dataset.hf_dataset.with_format("numpy")
    episodes, task_index = np.asarray(columns["episode_index"]), np.asarray(columns["task_index"])
    actions = np.stack(columns[F.ACTION])
    names = {int(i): name for name, i in zip(dataset.meta.tasks.index, dataset.meta.tasks["task_index"], strict=True)}
    tasks = [names[int(task_index[np.flatnonzero(episodes == e)[0]])] for e in range(len(TASKS))]
    assert tasks == sorted(TASKS)  # episode i plays task i mod 7
    assert np.asarray(columns[F.CONTACT]).any()
    for episode, task in enumerate(tasks):
        env = gym.make("plato/Block2D-v0", task=task)
        env.reset(seed=5 + episode)  # the recording's seed + episode id: the same start and goal
        np.testing.assert_array_equal(env.unwrapped.goal_demo, actions[episodes == episode])
        successes = [env.step(action)[4][F.INFO_IS_SUCCESS] for action in actions[episodes == episode]]
        assert any(successes), task
        env.close()

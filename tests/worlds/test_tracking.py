"""Contact from the robot's state and the tracked object state (``worlds/tracking.py``, ``tracked_contact``)."""

from __future__ import annotations

import numpy as np
import pytest

from plato_lerobot import features as F
from plato_lerobot.datasets.segment import SegmentationParams, segment
from plato_lerobot.play.demonstrator import ScriptedPlay
from plato_lerobot.worlds import tracking
from plato_lerobot.worlds.block2d.constants import BLOCK_CORNER_RADIUS, box_corners, quad_gap
from plato_lerobot.worlds.block2d.env import EGO_SIZE, Block2DEnv
from plato_lerobot.worlds.block3d_flat.env import Block3DFlatEnv
from plato_lerobot.worlds.panda.robot import FINGER_OPEN, GRIPPER_CLOSED
from plato_lerobot.worlds.playroom3d.env import Playroom3DEnv
from plato_lerobot.worlds.playroom3d.furniture import DRAWER_BOTTOM_Z, DRAWER_X, drawer_front_y


def test_quad_gap_of_touching_apart_and_turned_boxes():
    unit = np.ones((3, 2))
    a = box_corners(np.zeros((3, 2)), 10 * unit, np.zeros(3))
    b = box_corners(
        np.array([[10.0, 0.0], [15.0, 0.0], [0.0, 5.0 + 5 * np.sqrt(2) + 2]]),
        10 * unit,
        np.array([0.0, 0.0, np.pi / 4]),
    )
    np.testing.assert_allclose(quad_gap(a, b), [0.0, 5.0, 2.0], atol=1e-9)  # touching, 5 apart, corner 2 above


def test_box_gap_is_signed_and_turns_with_the_box():
    part = tracking.TrackedPart(
        np.zeros((3, 3)), tracking.yaw_matrices(np.array([0.0, 0.0, np.pi / 2])), np.array([[0.02, 0.01, 0.01]] * 3)
    )
    points = np.array([[0.0, 0.0, 0.0], [0.0, 0.05, 0.0], [0.0, 0.05, 0.0]])  # the last box's long side along y
    np.testing.assert_allclose(tracking.box_gap(points, part), [-0.01, 0.04, 0.03], atol=1e-9)
    np.testing.assert_allclose(tracking.width_along(part, np.array([[1.0, 0, 0]] * 3)), [0.04, 0.04, 0.02], atol=1e-9)


def test_smoothing_and_speed_stay_inside_their_episode():
    offsets = np.array([0, 4, 8])
    x = np.array([[0.0], [0.0], [0.0], [0.0], [10.0], [10.0], [10.0], [10.0]])
    np.testing.assert_array_equal(tracking.smooth_within_episodes(x, offsets, 3), x)
    positions = np.concatenate([x, np.zeros((8, 2))], axis=1)
    np.testing.assert_array_equal(tracking.speed_within_episodes(positions, offsets, 2, 10.0), np.zeros(8))


def block2d_states(ego_x: list[float], grab: list[float] | None = None):
    """Block2D agent and object states: a 40 x 40 block at (200, 100), the ego at ``ego_x``, y = 100."""
    n = len(ego_x)
    agent = np.zeros((n, 5), np.float32)
    agent[:, 0], agent[:, 1], agent[:, 4] = ego_x, 100.0, grab or [0.0] * n
    block = np.tile(np.array([200, 100, 0, 0, 0, 0, 40, 40], np.float32), (n, 1))
    return agent, block


def test_block2d_touching_or_tethered_is_contact_a_gap_is_not():
    touching = 200 - 20 - BLOCK_CORNER_RADIUS - EGO_SIZE / 2  # ego face on the block's rounded face
    agent, block = block2d_states([touching, touching - 10, touching - 30], grab=[0, 0, 1])
    contact = Block2DEnv.tracked_contact(agent, block, agent[:, 0:3], np.array([0, 1, 2, 3]), 10.0)
    assert contact.tolist() == [True, False, True]


def panda_states(tool: np.ndarray, gripper: np.ndarray, box_x: np.ndarray):
    """Panda agent and box states: a 4 x 4 x 4 cm box at (box_x, 0, 0.02), the hand pointing down at ``tool``."""
    n = len(tool)
    agent = np.zeros((n, 15), np.float32)
    agent[:, 0:3], agent[:, 3:6], agent[:, 12] = tool, [np.pi, 0.0, -np.pi / 2], gripper
    box = np.zeros((n, 15), np.float32)
    box[:, 0], box[:, 2], box[:, 12:15] = box_x, 0.02, 0.04
    return agent, box


def still(agent: np.ndarray) -> np.ndarray:
    """Waypoints at the hand's own pose: commands that hold it where it is."""
    return np.concatenate([agent[:, 0:6], agent[:, 12:13]], axis=1)


def gripper_for(opening: float) -> float:
    return GRIPPER_CLOSED * (1 - opening / (2 * FINGER_OPEN))


@pytest.mark.parametrize(("opening", "held"), [(0.041, True), (0.07, False)])
def test_panda_fingers_on_the_box_hold_it_open_fingers_around_it_do_not(opening, held):
    agent, box = panda_states(np.tile([0.0, 0.0, 0.03], (20, 1)), np.full(20, gripper_for(opening)), np.zeros(20))
    assert Block3DFlatEnv.tracked_contact(agent, box, still(agent), np.array([0, 20]), 10.0).all() == held


def test_playroom_a_hand_pressing_on_a_drawer_at_its_stop_touches_it():
    """The drawer does not move (it is fully out), but the hand at its front, beside the handle, is held back."""
    n = 10
    state = np.zeros((n, 19), np.float32)
    state[:, 2], state[:, 12:15] = 0.5, 0.04  # the block far off, up in the air
    front = drawer_front_y(0.0)
    agent, _ = panda_states(
        np.tile([DRAWER_X + 0.06, front + 0.03, DRAWER_BOTTOM_Z + 0.03], (n, 1)), np.full(n, 255.0), np.zeros(n)
    )
    pushing = still(agent)
    pushing[:, 1] -= 0.05  # the waypoint 5 cm inside the drawer front
    offsets = np.array([0, n])
    assert Playroom3DEnv.tracked_contact(agent, state, pushing, offsets, 10.0).all()
    assert not Playroom3DEnv.tracked_contact(agent, state, still(agent), offsets, 10.0).any()


def test_panda_a_push_moves_the_box_a_hover_or_a_slide_away_does_not():
    n = 30
    box_x = np.concatenate([np.zeros(10), np.linspace(0, 0.1, 10), np.full(10, 0.1)])  # still, pushed, still
    tool = np.zeros((n, 3))
    tool[:, 0], tool[:, 2] = box_x - 0.035, 0.02  # 1.5 cm behind the box's face all along
    agent, box = panda_states(tool, np.full(n, GRIPPER_CLOSED), box_x)
    contact = Block3DFlatEnv.tracked_contact(agent, box, still(agent), np.array([0, n]), 10.0)
    assert not contact[:8].any() and contact[11:19].all() and not contact[22:].any()
    agent[:, 0] -= 0.2  # the box slides on with nobody near it
    assert not Block3DFlatEnv.tracked_contact(agent, box, still(agent), np.array([0, n]), 10.0).any()


def test_block3d_play_tracked_contact_agrees_with_the_contact_sensor():
    """Two episodes of real Block3D-Flat play: the interaction frames of both segmentations overlap (IoU)."""
    env, states, objects, actions, contact, offsets = Block3DFlatEnv(render_mode=None), [], [], [], [], [0]
    for seed in (9101, 9102):  # seeds no recording of the project uses
        obs, info = env.reset(seed=seed)
        play = ScriptedPlay("block3d_flat", np.random.default_rng(seed))
        play.reset(obs)
        while (action := play.act(obs)) is not None:
            states.append(obs[F.ENV_AGENT_POS]), objects.append(obs[F.ENV_ENVIRONMENT_STATE])
            actions.append(action), contact.append(info[F.INFO_CONTACT])
            obs, _, _, _, info = env.step(action)
        offsets.append(len(states))
    env.close()
    offsets, params = np.array(offsets), SegmentationParams(max_interaction_length=100)
    tracked = Block3DFlatEnv.tracked_contact(np.array(states), np.array(objects), np.array(actions), offsets, 10.0)
    phase = [
        segment(c, offsets, params, np.random.default_rng(0)).columns[F.PHASE] == 1
        for c in (np.array(contact), tracked)
    ]
    assert (phase[0] & phase[1]).sum() / (phase[0] | phase[1]).sum() > 0.8

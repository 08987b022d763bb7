"""Every feature key, column name, dtype and shape of the project, in one place.

The names here are the data contract (README.md, 'Data contract') between the worlds, the recorder, the
segmentation transform, the policies and evaluation. Import them; never spell a key twice.
"""

from __future__ import annotations

# --- Environment observation keys (gymnasium Dict observation) --------------------------
# LeRobot maps ``agent_pos`` -> ``observation.state`` and ``environment_state`` ->
# ``observation.environment_state``, and passes any other array key ``k`` through as
# ``observation.k`` (so ``goal`` arrives as ``observation.goal``).
ENV_AGENT_POS = "agent_pos"
ENV_ENVIRONMENT_STATE = "environment_state"
ENV_GOAL = "goal"
INFO_CONTACT = "contact"
INFO_IS_SUCCESS = "is_success"
INFO_BLOWUP = "blowup"

# --- Dataset / policy feature keys ------------------------------------------------------
OBS_STATE = "observation.state"  # robot proprioception r
OBS_ENV_STATE = "observation.environment_state"  # object state o
OBS_GOAL = "observation.goal"  # goal object state o_g, same layout as OBS_ENV_STATE
ACTION = "action"  # waypoint target tracked by the world's P-law controller
TASK = "task"  # LeRobot task string: the scripted primitive's name (analysis only)

ENV_TO_DATASET_KEY = {
    ENV_AGENT_POS: OBS_STATE,
    ENV_ENVIRONMENT_STATE: OBS_ENV_STATE,
    ENV_GOAL: OBS_GOAL,
}

# --- Raw play columns -------------------------------------------------------------------
CONTACT = "contact"  # bool (1,): robot touches or tethers a task object / drawer / cabinet

# --- Per-episode columns of meta/episodes written by plato-record (datasets/episode_ids.py) --
EPISODE_ID_COLUMN = "plato_episode_id"  # int: episode i of the recording, played with seed plato_seed + i
RECORDING_SEED_COLUMN = "plato_seed"  # int: the recording's --seed

# --- Columns added by the segmentation transform (``plato-segment``) ---------------------
# All range columns are *episode-relative* frame indices (like LeRobot's ``frame_index``),
# so they stay valid when a subset of episodes is loaded.
CONTACT_SMOOTHED = "contact_smoothed"  # bool (1,): dilated contact, [t-3, t+2]
# int64 (1,): id of the interaction a phase 0/1 frame leads to or is in, -1 otherwise. plato-segment
# numbers them 0..K-1 over its output, but LeRobot's merge, split and delete keep the values, so
# after a merge two sources share ids: an interaction is (episode_index, interaction_index), and
# only that pair is unique (the sampler's interaction_table groups by it).
INTERACTION_INDEX = "interaction_index"
PHASE = "phase"  # int64 (1,): PHASE_* below
INTERACTION_START = "interaction_start"  # int64 (1,): c_s of the frame's interaction (-1 if none)
INTERACTION_END = "interaction_end"  # int64 (1,): c_e (exclusive) of the frame's interaction (-1 if none)
PRE_START = "pre_start"  # int64 (1,): start of the pre-interaction region (previous run's c_e, or 0)
GOAL_END = "goal_end"  # int64 (1,): end (exclusive) of the post-interaction region (next run's c_s, or N)

PHASE_UNASSIGNED = -1  # inside, or just before, a contact run discarded as too long
PHASE_PRE_INTERACTION = 0
PHASE_INTERACTION = 1
PHASE_POST_INTERACTION = 2  # after the episode's last kept interaction (or an episode without any)

SEGMENTATION_COLUMNS = (
    CONTACT_SMOOTHED,
    INTERACTION_INDEX,
    PHASE,
    INTERACTION_START,
    INTERACTION_END,
    PRE_START,
    GOAL_END,
)

FPS = 10  # every world is controlled at 10 Hz (docs/reference.md, 'Control rate')


def scalar_feature(dtype: str) -> dict:
    """LeRobot feature entry for a per-frame scalar column (LeRobot stores scalars as shape (1,))."""
    return {"dtype": dtype, "shape": (1,), "names": None}


def vector_feature(names: list[str]) -> dict:
    """LeRobot feature entry for a float32 vector whose entries are named, e.g. ``["x", "y"]``."""
    return {"dtype": "float32", "shape": (len(names),), "names": names}


def segmentation_features() -> dict[str, dict]:
    """LeRobot features of the columns the segmentation transform adds (``OBS_GOAL`` aside)."""
    features = {CONTACT_SMOOTHED: scalar_feature("bool")}
    for key in SEGMENTATION_COLUMNS[1:]:
        features[key] = scalar_feature("int64")
    return features

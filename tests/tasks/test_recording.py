"""RecordEpisode writes videos and trajectories for the hybrid Dict action space, headless."""

from __future__ import annotations

import h5py
import numpy as np

from maniskill_hybrid.expert import ScriptedExpert, run_episode
from maniskill_hybrid.wrappers import RecordEpisode

from .conftest import make


def test_record_video_and_trajectory(tmp_path):
    env = make("HybridPick-v1", render_mode="rgb_array")
    expert = ScriptedExpert(env)
    env = RecordEpisode(env, str(tmp_path), save_trajectory=True, save_video=True, video_fps=20)
    assert set(env.action_space.spaces) == {"joint_vel", "suction"}
    result = run_episode(env, expert, seed=0)
    env.close()
    assert result["success"]
    videos = list(tmp_path.glob("*.mp4"))
    assert videos and videos[0].stat().st_size > 10_000
    with h5py.File(next(tmp_path.glob("*.h5"))) as f:
        actions = f["traj_0"]["actions"][:]
        assert actions.shape == (result["steps"], 7)
        assert set(np.unique(actions[:, -1])) <= {-1.0, 1.0}  # suction stored as -1/+1
        assert "suction" in f["traj_0"]["env_states"]

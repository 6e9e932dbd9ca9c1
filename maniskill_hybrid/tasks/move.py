"""HybridMove-v1: take the target by suction and carry it to a goal on the table."""

from __future__ import annotations

import numpy as np
import sapien
import torch
from mani_skill.utils.building import actors
from mani_skill.utils.registration import register_env

from .base import HybridTaskEnv


@register_env("HybridMove-v1", max_episode_steps=100)
class HybridMoveEnv(HybridTaskEnv):
    """
    **Task Description:**
    Take the target object by suction and carry it, held, to a goal on the table (green
    sphere at the height the target rests at).

    **Randomizations:**
    - objects, poses, masses and friction as in HybridReach-v1
    - the goal: in the spawn region, at least ``goal_clearance`` (0.12 m) from the target

    **Success Conditions:**
    - the target is held and its centre is within ``goal_threshold`` (0.03 m) of the goal,
      so it is carried low over the table, not lifted high

    **Fail Conditions:**
    - as in HybridReach-v1
    """

    goal_threshold = 0.03

    def _build_goal_site(self):
        return actors.build_sphere(
            self.scene, radius=self.goal_threshold, color=[0.1, 0.9, 0.2, 0.6], name="goal_site",
            body_type="kinematic", add_collision=False, initial_pose=sapien.Pose(p=[0, 0, 0.3]),
        )

    def _sample_goal(self, rng: np.random.RandomState, target_xy: np.ndarray, target_half: np.ndarray) -> np.ndarray:
        return self._sample_table_goal(rng, target_xy, target_half)

    def _success(self, state: dict[str, torch.Tensor]) -> torch.Tensor:
        return state["is_grasped"] & (state["object_to_goal_dist"] < self.goal_threshold)

"""HybridReach-v1: bring the suction tip to the target object."""

from __future__ import annotations

import numpy as np
import torch
from mani_skill.utils.registration import register_env

from .base import HybridTaskEnv
from .core import TaskCore
from .expert_plan import ExpertPlan
from .step_state import StepState


class ReachTask(TaskCore):
    """The rules of HybridReach-v1, whatever simulates it (see ``HybridReachEnv``)."""

    reach_threshold = 0.02
    expert_plan = ExpertPlan(attach=False)
    _goal_keep_out = False

    def _sample_goal(
        self, rng: np.random.RandomState, target_xy: np.ndarray, target_half: np.ndarray
    ) -> np.ndarray:
        # The goal of Reach is the target itself; p_og stays near zero unless it is pushed.
        return np.array([target_xy[0], target_xy[1], target_half[2]], np.float32)

    def _success(self, state: StepState) -> torch.Tensor:
        return state.tip_to_object_dist < self.reach_threshold

    # Reach has one stage: no transport potential, no velocity reward.
    def _stage_potentials(self, state: StepState) -> torch.Tensor:
        approach = super()._stage_potentials(state)[:, 0]
        return torch.stack([approach, torch.zeros_like(approach)], dim=1)

    def _velocity_reward(self, state: StepState, object_to_goal: torch.Tensor) -> torch.Tensor:
        return torch.zeros_like(state.tip_to_object_dist)

    def _stages(self, state: StepState) -> dict[str, torch.Tensor]:
        return dict(approached=state.tip_to_object_dist < 2 * self.reach_threshold)


@register_env("HybridReach-v1", max_episode_steps=100)
class HybridReachEnv(ReachTask, HybridTaskEnv):
    """
    **Task Description:**
    Bring the suction tip of the arm to the target object, one of several objects on the table.
    The suction command is part of the action but not needed here.

    **Randomizations:**
    - which objects of the split appear (target + ``num_distractors``), their positions
      (non-overlapping, in the spawn region), yaw, mass and friction
    - the arm's initial joint positions (home + N(0, ``robot_init_qpos_noise``))

    **Success Conditions:**
    - the tip is within ``reach_threshold`` (0.02 m) of the target's surface

    **Fail Conditions:**
    - a link other than the base touches the table or floor; the arm touches itself; a joint
      comes within ``joint_limit_margin`` of a limit; the target leaves the workspace
    """

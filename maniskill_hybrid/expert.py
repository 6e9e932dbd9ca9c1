"""A scripted, non-learning expert for every task, driving the hybrid action interface.

It proves each task is solvable and the suction works, and it is the demo policy. It reads
the simulator's state (privileged: object poses, the goal) and moves the suction tip through
task-space waypoints: above the target's top face, down onto it with suction ON, then to the
goal, and for Put down onto the region with suction OFF. Each task declares its plan
(``expert_plan``, :class:`~maniskill_hybrid.tasks.expert_plan.ExpertPlan`). Damped least-squares differential IK
(the simulator's Jacobian: SAPIEN's Pinocchio model, PyBullet's own) turns the tip's desired twist into joint
velocities, normalized by the arm's speed limits: exactly the action a learned policy emits.
Single env: physx_cpu, or the PyBullet twins.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from .geometry import quat_to_matrix
from .tasks.core import TaskCore

DOWN = np.array([0.0, 0.0, -1.0])


@dataclass
class ExpertGains:
    """Speeds and tolerances of the waypoint controller."""

    position_gain: float = 6.0
    """1/s: desired tip speed per metre of error."""
    max_speed: float = 0.45
    """m/s: tip speed cap while moving freely."""
    descend_speed: float = 0.12
    """m/s: tip speed cap in the last centimetres above a surface."""
    rotation_gain: float = 4.0
    damping: float = 0.03
    """Damped least-squares lambda."""
    posture_gain: float = 0.5
    """Pull toward the home posture in the null space (redundant arms)."""
    pre_grasp_height: float = 0.08
    carry_height: float = 0.1
    """m: clearance above the table while carrying toward a goal on the table."""
    waypoint_tolerance: float = 0.012


class ScriptedExpert:
    """``act()`` returns a hybrid action dict for the env's current state."""

    def __init__(self, env, gains: ExpertGains | None = None):
        base = env.unwrapped
        if not isinstance(base, TaskCore):
            raise ValueError(
                f"ScriptedExpert needs a maniskill_hybrid task, got {type(base).__name__}"
            )
        if base.num_envs != 1 or base.gpu_sim_enabled:
            raise ValueError("ScriptedExpert runs one env on physx_cpu")
        self.env = base
        self.gains = gains or ExpertGains()
        self.plan = base.expert_plan
        self.speed_limits = np.asarray(base.arm_class.speed_limits, dtype=np.float64)
        self.home = np.asarray(base.arm_class.home_qpos, dtype=np.float64)
        self.reset()

    def reset(self) -> None:
        self.phase = "approach"
        self._release_height: float | None = None
        self._lift_height = 0.0
        self._grasp: tuple[int, np.ndarray, np.ndarray] | None = None
        """(target, grasp point in the object's frame, the object's up axis when chosen)."""

    # -- state ----------------------------------------------------------------------------------
    def _target_state(self):
        env = self.env
        target = env.pool.chosen[:, 0]
        raw = env.pool.raw_pose_of(target)
        rotation = quat_to_matrix(raw[:, 3:])[0].numpy()
        raw = raw[0].numpy()
        k = int(target[0])
        # The grasp point is chosen once per episode (in the object's frame) and again only if
        # the object is turned over: the choice looks at the whole surface (~30 ms).
        if (
            self._grasp is None
            or self._grasp[0] != k
            or float(self._grasp[2] @ rotation[:, 2]) < 0.94
        ):
            points, normals = env.pool.surface_of(target, torch.as_tensor(raw)[None], normals=True)
            grasp = _grasp_point(points[0].numpy(), normals[0].numpy(), raw[:2])
            self._grasp = (k, rotation.T @ (grasp - raw[:3]), rotation[:, 2].copy())
        return raw, rotation @ self._grasp[1] + raw[:3]

    # -- control --------------------------------------------------------------------------------
    def _joint_velocity(
        self, tip: np.ndarray, axis: np.ndarray, goal: np.ndarray, max_speed: float
    ) -> np.ndarray:
        g = self.gains
        q = self.env._qpos()[0].numpy().astype(np.float64)
        jac = self.env._tip_jacobian(q)  # [6, dof], linear first
        v = g.position_gain * (goal - tip)
        speed = np.linalg.norm(v)
        if speed > max_speed:
            v *= max_speed / speed
        w = g.rotation_gain * np.cross(axis, DOWN)
        twist = np.concatenate([v, w])
        jjt = jac @ jac.T + (g.damping**2) * np.eye(6)
        dq = jac.T @ np.linalg.solve(jjt, twist)
        if jac.shape[1] > 6:  # redundant arm: drift toward home in the null space
            null = np.eye(jac.shape[1]) - np.linalg.pinv(jac) @ jac
            dq += null @ (g.posture_gain * (self.home - q))
        return np.clip(dq / self.speed_limits, -1.0, 1.0)

    def act(self) -> dict[str, np.ndarray | int]:
        env, g = self.env, self.gains
        tip_raw = env._tip_pose()
        tip = tip_raw[0, :3].numpy()
        axis = quat_to_matrix(tip_raw[:, 3:])[0, :, 2].numpy()
        obj, grasp = self._target_state()
        held = bool(env.suction.held[0] == env.pool.chosen[0, 0])
        goal = env.goal_pos[0].numpy()
        suction = 1 if held else 0
        speed = g.max_speed

        if self.phase == "approach":
            waypoint = grasp + [0, 0, g.pre_grasp_height]
            if np.linalg.norm(waypoint - tip) < g.waypoint_tolerance:
                self.phase = "descend"
        if self.phase == "descend":
            waypoint = grasp - [0, 0, 0.003]
            speed = g.descend_speed
            if not self.plan.attach:  # touch only
                waypoint = grasp + [0, 0, 0.005]
            elif np.linalg.norm(grasp - tip) < 0.02:
                suction = 1
            if held:
                self.phase = "lift"
                self._lift_height = max(tip[2], goal[2] + (tip[2] - obj[2])) + g.carry_height
        offset = tip - obj[:3]  # tip relative to the held object's centre
        if self.phase == "lift":
            waypoint = np.array([tip[0], tip[1], self._lift_height])
            if self.plan.carry == "direct" or tip[2] > waypoint[2] - g.waypoint_tolerance:
                self.phase = "carry"
        if self.phase == "carry":
            if self.plan.carry == "direct":
                waypoint = goal + offset
            else:
                waypoint = np.array(
                    [goal[0] + offset[0], goal[1] + offset[1], max(tip[2], goal[2] + offset[2])]
                )
                if np.linalg.norm(waypoint[:2] - tip[:2]) < g.waypoint_tolerance:
                    self.phase = "lower"
        if self.phase == "lower":
            speed = g.descend_speed
            if not self.plan.release_at_goal:
                waypoint = goal + offset
            else:  # bring the object's bottom a few millimetres above the table, then let go
                half_z = float(env.pool.half_extents[0, env.pool.chosen[0, 0], 2])
                waypoint = np.array(
                    [goal[0] + offset[0], goal[1] + offset[1], half_z + 0.004 + offset[2]]
                )
                if obj[2] - half_z < 0.008:
                    self.phase = "retreat"
                    self._release_height = tip[2]
        if self.phase == "retreat":
            suction = 0
            waypoint = np.array([tip[0], tip[1], (self._release_height or tip[2]) + 0.08])
            speed = g.descend_speed
        if self.phase in ("lift", "carry", "lower") and not held:
            self.phase = "approach"  # dropped it: start over
            suction = 0

        joint_vel = self._joint_velocity(tip, axis, waypoint, speed)
        return {"joint_vel": joint_vel.astype(np.float32), "suction": int(suction)}


CUP_RADIUS = 0.016
"""m: the cup's face; the grasp point needs that much free space around it."""


def _grasp_point(points: np.ndarray, normals: np.ndarray, centre_xy: np.ndarray) -> np.ndarray:
    """Where to put the cup on a surface sample (world frame): an upward face the cup can reach
    (nothing within its radius rises above it: not a pocket, a lower step or the floor seen
    through a hole) with the most flat face around it, nearest the object's centre."""
    up = normals[:, 2] > 0.9
    if not up.any():  # no flat top face: take the highest points
        up = points[:, 2] >= points[:, 2].max() - 0.003
    candidates = np.flatnonzero(up)
    near = np.linalg.norm(points[candidates, None, :2] - points[None, :, :2], axis=-1) < CUP_RADIUS
    rise = points[None, :, 2] - points[candidates, None, 2]
    clear = ~(near & (rise > 0.004)).any(axis=1)
    support = (near & up[None, :] & (np.abs(rise) < 0.004)).sum(axis=1)
    if clear.any():
        support = np.where(clear, support, -1)
    best = candidates[support >= 0.7 * support.max()]
    return points[best[np.argmin(np.linalg.norm(points[best, :2] - centre_xy, axis=1))]]


def run_episode(env, expert: ScriptedExpert, seed: int | None = None) -> dict:
    """Run one episode with the expert; returns success, steps, return and the fail reason."""
    env.reset(seed=seed)
    expert.reset()
    total, steps, info = 0.0, 0, {}
    while True:
        _, reward, terminated, truncated, info = env.step(expert.act())
        total += float(torch.as_tensor(reward).sum())
        steps += 1
        if bool(torch.as_tensor(terminated).any() or torch.as_tensor(truncated).any()):
            break
    return {
        "success": bool(torch.as_tensor(info["success"]).any()),
        "steps": steps,
        "return": total,
        "fail_reason": int(torch.as_tensor(info["fail_reason"]).flatten()[0]),
    }

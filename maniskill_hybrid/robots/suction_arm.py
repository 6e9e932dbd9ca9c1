"""The shared shape of every suction arm: joint-velocity control and a suction tip frame."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
import torch
from mani_skill.agents.base_agent import BaseAgent
from mani_skill.utils.structs import Link
from mani_skill.utils.structs.pose import Pose

from .controller import joint_velocity_config

CONTROL_MODE = "pd_joint_vel"
"""The one control mode of every suction arm: normalized joint velocities, integrated."""


class SuctionArm(BaseAgent):
    """A fixed-base arm with a suction cup. Subclasses name their joints, limits and links.

    The cup itself is a link of the arm description; grasping is done by
    :class:`maniskill_hybrid.robots.suction.SuctionCup`, which the task owns because it needs
    the objects.
    """

    arm_joint_names: ClassVar[list[str]]
    """Actuated joints, base to flange."""
    speed_limits: ClassVar[list[float]]
    """Joint speed limits in rad/s: action 1.0 commands this speed."""
    effort_limits: ClassVar[list[float]]
    """Joint torque limits in Nm: the PD drive's force limit."""
    stiffness: ClassVar[float | list[float]] = 2000.0
    damping: ClassVar[float | list[float]] = 200.0
    cup_link_name: ClassVar[str] = "suction_cup"
    """The cup link: its contacts with the table count as end-effector collisions."""
    tip_link_name: ClassVar[str] = "suction_tip"
    """A frame at the cup's face; its +z axis points out of the cup."""
    base_link_names: ClassVar[tuple[str, ...]] = ()
    """Links allowed to touch the table (the base and what sits on its mount)."""
    home_qpos: ClassVar[np.ndarray]
    """Joint positions with the cup over the table, pointing down."""

    @property
    def _controller_configs(self):
        return {
            CONTROL_MODE: joint_velocity_config(
                self.arm_joint_names,
                self.speed_limits,
                self._control_freq,
                self.stiffness,
                self.damping,
                self.effort_limits,
            )
        }

    def _after_init(self):
        links = {link.name: link for link in self.robot.get_links()}
        self.tip: Link = links[self.tip_link_name]
        self.cup: Link = links[self.cup_link_name]
        self.dof = len(self.arm_joint_names)
        limits = self.robot.get_qlimits()[0]
        self.qlimits = limits.to(self.device)

    @property
    def tip_pose(self) -> Pose:
        return self.tip.pose

    def tip_raw_pose(self) -> torch.Tensor:
        """[N, 7] tip pose (p, wxyz); on one CPU env read straight from SAPIEN (4x cheaper)."""
        if self.scene.num_envs == 1 and not self.scene.gpu_sim_enabled:
            pose = self.tip._objs[0].entity_pose
            return torch.from_numpy(np.concatenate([pose.p, pose.q]).astype(np.float32))[None]
        return self.tip.pose.raw_pose

    def tip_axis(self) -> torch.Tensor:
        """Unit vector along which the cup points, [N, 3] (the tip frame's +z)."""
        w, x, y, z = self.tip.pose.q.unbind(-1)
        return torch.stack(
            [2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)], dim=-1
        )

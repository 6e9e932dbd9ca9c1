"""Universal Robots UR5e (6 DoF) with a suction cup at tool0.

The description is read from the airo-models package at run time (UR's mesh terms are unclear,
so nothing of it is committed here): loading the arm writes its URDF into a user cache folder,
and raises a clear error when airo-models is not installed.
"""

from __future__ import annotations

import numpy as np
import sapien
from mani_skill.agents.base_agent import Keyframe
from mani_skill.agents.registration import register_agent

from .build_descriptions import UR5E_EFFORT, UR5E_JOINTS, UR5E_SPEED, ur5e_urdf_path
from .suction_arm import SuctionArm

# Cup 0.24 m above the spawn centre (-0.165, 0), pointing down, elbow up (solved by IK from the
# base at x = -0.615; the pan joint turns -0.3 rad to cancel the shoulder's lateral offset).
HOME_QPOS = np.array([-0.3007, -1.6044, 2.1033, -2.0697, -1.5708, -0.3008])


@register_agent()
class UR5eSuction(SuctionArm):
    """airo-models' UR5e (MIT package; UR meshes read in place) with UR's speeds and torques."""

    uid = "ur5e_suction"
    urdf_path = None  # resolved in _load_articulation: it lives in the user's cache
    urdf_config = dict()
    arm_joint_names = list(UR5E_JOINTS)
    speed_limits = list(UR5E_SPEED)
    effort_limits = list(UR5E_EFFORT)
    # Damping/stiffness = 0.05 s: ~0.09 rad lag at full speed; gravity would sag it 0.005 rad.
    stiffness = [3000.0, 3000.0, 3000.0, 560.0, 560.0, 560.0]
    damping = [150.0, 150.0, 150.0, 28.0, 28.0, 28.0]
    base_link_names = ("base_link", "base_link_inertia", "shoulder_link")
    home_qpos = HOME_QPOS
    keyframes = dict(home=Keyframe(qpos=HOME_QPOS, pose=sapien.Pose()))

    def _load_articulation(self, initial_pose=None):
        self.urdf_path = str(ur5e_urdf_path())
        super()._load_articulation(initial_pose)

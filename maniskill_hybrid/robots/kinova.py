"""Kinova Gen3 (7 DoF) with a suction cup at the flange."""

from __future__ import annotations

import numpy as np
import sapien
from mani_skill.agents.base_agent import Keyframe
from mani_skill.agents.registration import register_agent

from .paths import urdf_path
from .suction_arm import SuctionArm

KINOVA_JOINTS = tuple(f"joint_{i}" for i in range(1, 8))
KINOVA_SPEED = (1.3963, 1.3963, 1.3963, 1.3963, 1.2218, 1.2218, 1.2218)
"""Gen3 maximum joint speeds (rad/s) from Kinova's specification: large actuators (joints 1-4)
1.39 rad/s (80 deg/s), small ones (5-7) 1.22 rad/s (70 deg/s). The 0.8727 rad/s (50 deg/s) also
quoted for the Gen3 is a lower, software-imposed cap; the other arms use their hardware maxima,
so this one does too."""
KINOVA_EFFORT = (39.0, 39.0, 39.0, 39.0, 9.0, 9.0, 9.0)
"""Gen3 actuator peak torques (Nm): large 39, small 9 (robosuite's 32/13 mixes them up)."""
KINOVA_LIMITS = (None, 2.41, None, 2.66, None, 2.23, None)
"""Joints 2, 4, 6 have these +- limits (rad); 1, 3, 5, 7 turn without end (written as +-2 pi so
that joint-limit checks and normalizers stay finite; no episode winds a joint a full turn)."""

# Cup 0.24 m above the spawn centre (-0.165, 0), pointing down, in Kinova's elbow-up posture
# (joints 3 and 7 at pi and pi/2; solved by IK from the base at x = -0.615).
HOME_QPOS = np.array([0.0, 0.4909, 3.1416, -1.7227, 0.0, -0.928, 1.5708])


@register_agent()
class KinovaSuction(SuctionArm):
    """robosuite's Gen3 MJCF (MIT; meshes BSD-3 Kinova) converted to URDF, datasheet speeds and torques."""

    uid = "kinova_suction"
    urdf_path = str(urdf_path("kinova"))
    urdf_config = dict()
    arm_joint_names = list(KINOVA_JOINTS)
    speed_limits = list(KINOVA_SPEED)
    effort_limits = list(KINOVA_EFFORT)
    # Damping/stiffness = 0.05 s: ~0.04 rad lag at full speed; gravity would sag it 0.006 rad.
    stiffness = [2500.0, 2500.0, 2500.0, 2500.0, 600.0, 600.0, 600.0]
    damping = [125.0, 125.0, 125.0, 125.0, 30.0, 30.0, 30.0]
    base_link_names = ("base_link", "shoulder_link")
    home_qpos = HOME_QPOS
    keyframes = dict(home=Keyframe(qpos=HOME_QPOS, pose=sapien.Pose()))

"""KUKA LBR iiwa 14 R820 (7 DoF) with a suction cup at the flange."""

from __future__ import annotations

import math

import numpy as np
import sapien
from mani_skill.agents.base_agent import Keyframe
from mani_skill.agents.registration import register_agent

from .paths import urdf_path
from .suction_arm import SuctionArm

KUKA_JOINTS = tuple(f"lbr_iiwa_joint_{i}" for i in range(1, 8))
KUKA_SPEED_DEG = (85, 85, 100, 75, 130, 135, 135)
"""LBR iiwa 14 R820 joint speeds (deg/s, KUKA's data sheet)."""
KUKA_SPEED = tuple(round(math.radians(v), 4) for v in KUKA_SPEED_DEG)
KUKA_EFFORT = (320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0)
"""LBR iiwa 14 R820 maximum joint torques (Nm)."""

# Cup 0.24 m above the spawn centre (-0.165, 0), pointing down, elbow up (solved by IK from the
# base at x = -0.715: the tip sits 0.55 m in front of it).
HOME_QPOS = np.array([0.0, 0.6486, 0.0, -1.6588, 0.0, 0.8342, 0.0])


@register_agent()
class KukaSuction(SuctionArm):
    """pybullet_data's iiwa (zlib / BSD-2) with KUKA's datasheet speeds and torques."""

    uid = "kuka_suction"
    urdf_path = str(urdf_path("kuka"))
    urdf_config = dict()
    arm_joint_names = list(KUKA_JOINTS)
    speed_limits = list(KUKA_SPEED)
    effort_limits = list(KUKA_EFFORT)
    # Damping/stiffness = 0.05 s: the PD lags ~0.07 rad behind a full-speed target; gravity
    # (off in the tasks, as ManiSkill balances it) would sag the home pose by 0.004 rad.
    stiffness = [8000.0, 8000.0, 4400.0, 4400.0, 2750.0, 1000.0, 1000.0]
    damping = [400.0, 400.0, 220.0, 220.0, 140.0, 50.0, 50.0]
    base_link_names = ("lbr_iiwa_link_0", "lbr_iiwa_link_1")
    home_qpos = HOME_QPOS
    keyframes = dict(home=Keyframe(qpos=HOME_QPOS, pose=sapien.Pose()))

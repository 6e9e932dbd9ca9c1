"""UFACTORY 850 (6 DoF) with a suction cup at the flange: the default arm of every task."""

from __future__ import annotations

import numpy as np
import sapien
from mani_skill.agents.base_agent import Keyframe
from mani_skill.agents.registration import register_agent

from .paths import urdf_path
from .suction_arm import SuctionArm

UF850_JOINTS = tuple(f"joint{i}" for i in range(1, 7))
UF850_SPEED = (3.14,) * 6
"""rad/s, every joint (UFACTORY's UF850 datasheet: 180 deg/s)."""
UF850_EFFORT = (200, 200, 90, 68, 19, 19)
"""Joint torque limits (Nm) of UFACTORY's public xarm_ros2 description."""

# Flange 0.45 m in front of the base, 0.30 m up, pointing down (the UF850's specified home
# pose); the cup then hangs 0.06 m lower.
HOME_QPOS = np.array([0.0, -0.3872, -0.7833, 0.0, -0.3961, 0.0])


@register_agent()
class UF850Suction(SuctionArm):
    uid = "uf850_suction"
    urdf_path = str(urdf_path("uf850"))
    urdf_config = dict()
    arm_joint_names = list(UF850_JOINTS)
    speed_limits = list(UF850_SPEED)
    effort_limits = list(UF850_EFFORT)
    # Damping/stiffness ~0.03 s: the PD lags ~0.1 rad behind a full-speed (3.14 rad/s) target.
    stiffness = [10000.0, 10000.0, 8000.0, 3000.0, 2000.0, 2000.0]
    damping = [300.0, 300.0, 240.0, 90.0, 60.0, 60.0]
    base_link_names = ("link_base", "link1")
    home_qpos = HOME_QPOS
    keyframes = dict(home=Keyframe(qpos=HOME_QPOS, pose=sapien.Pose()))

"""UFACTORY 850 (6 DoF) with a suction cup at the flange: the default arm of every task."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import sapien
from mani_skill.agents.base_agent import Keyframe
from mani_skill.agents.registration import register_agent

from .build_uf850_urdf import JOINTS, SPEED_LIMIT
from .suction_arm import SuctionArm

URDF = Path(__file__).parent / "descriptions" / "uf850" / "uf850_suction.urdf"

# Flange 0.45 m in front of the base, 0.30 m up, pointing down (ROBOTS.md); the cup then
# hangs 0.06 m lower.
HOME_QPOS = np.array([0.0, -0.3872, -0.7833, 0.0, -0.3961, 0.0])


@register_agent()
class UF850Suction(SuctionArm):
    uid = "uf850_suction"
    urdf_path = str(URDF)
    urdf_config = dict()
    arm_joint_names = [j.name for j in JOINTS]
    speed_limits = [SPEED_LIMIT] * 6
    effort_limits = [j.effort for j in JOINTS]
    # Damping/stiffness ~0.03 s: the PD lags ~0.1 rad behind a full-speed (3.14 rad/s) target.
    stiffness = [10000.0, 10000.0, 8000.0, 3000.0, 2000.0, 2000.0]
    damping = [300.0, 300.0, 240.0, 90.0, 60.0, 60.0]
    base_link_names = ("link_base", "link1")
    home_qpos = HOME_QPOS
    keyframes = dict(home=Keyframe(qpos=HOME_QPOS, pose=sapien.Pose()))

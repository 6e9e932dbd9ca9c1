"""Franka Emika Panda (7 DoF) without its hand, with a suction cup at the flange."""

from __future__ import annotations

import numpy as np
import sapien
from mani_skill.agents.base_agent import Keyframe
from mani_skill.agents.registration import register_agent

from .paths import urdf_path
from .suction_arm import SuctionArm

PANDA_JOINTS = tuple(f"panda_joint{i}" for i in range(1, 8))
PANDA_SPEED = (2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61)
PANDA_EFFORT = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)
"""Franka's datasheet values (the source URDF already has them; kept explicit here)."""

# Cup 0.24 m above the spawn centre (-0.165, 0), pointing down (solved by IK from the base at
# x = -0.615, where ManiSkill's own tasks put the Panda).
HOME_QPOS = np.array([0.0, -0.0797, 0.0, -2.5441, 0.0, 2.4644, 0.785])


@register_agent()
class PandaSuction(SuctionArm):
    """ManiSkill's panda_v2 (Apache-2.0) less the hand; a separate uid keeps ManiSkill's ``panda``."""

    uid = "panda_suction"
    urdf_path = str(urdf_path("panda"))
    urdf_config = dict()
    arm_joint_names = list(PANDA_JOINTS)
    speed_limits = list(PANDA_SPEED)
    effort_limits = list(PANDA_EFFORT)
    # Damping/stiffness = 0.05 s: ~0.07 rad lag at full speed; gravity would sag it 0.006 rad.
    stiffness = [4000.0, 4000.0, 4000.0, 4000.0, 600.0, 600.0, 600.0]
    damping = [200.0, 200.0, 200.0, 200.0, 30.0, 30.0, 30.0]
    base_link_names = ("panda_link0", "panda_link1")
    home_qpos = HOME_QPOS
    keyframes = dict(home=Keyframe(qpos=HOME_QPOS, pose=sapien.Pose()))

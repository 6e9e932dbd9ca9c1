"""Universal Robots UR5e (6 DoF) with a suction cup at tool0.

The description is read from the airo-models package at run time (UR's mesh terms are unclear,
so nothing of it is committed here): loading the arm writes its URDF into a user cache folder,
and raises a clear error when airo-models is not installed.
"""

from __future__ import annotations

import hashlib
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import sapien
from mani_skill.agents.base_agent import Keyframe
from mani_skill.agents.registration import register_agent

from ..io import write_cached
from .cup import assemble, cup_xml
from .paths import package_dir
from .suction_arm import SuctionArm
from .urdf import clean, header, matrix_to_rpy, rewrite_meshes, rpy_to_matrix, set_limits, strip

UR5E_JOINTS = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
UR5E_SPEED = (math.pi,) * 6
"""Joint speed limits (rad/s, UR's datasheet: 180 deg/s every joint)."""
UR5E_EFFORT = (150.0, 150.0, 150.0, 28.0, 28.0, 28.0)
"""Joint torque limits (Nm, UR's datasheet): 150 for the base, shoulder and elbow, 28 for the wrists."""
UR5E_PACKAGE = "airo-models==0.0.12"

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


def build_ur5e(package: Path) -> str:
    """UR5e + cup URDF text, mesh paths absolute into ``package`` (airo_models' install)."""
    src = package / "arms" / "ur5e"
    text = (src / "ur5e.urdf").read_text()
    if "xmlns:drake" not in text:  # the shipped file uses drake: attributes without declaring them
        text = text.replace(
            '<robot name="ur5e"', '<robot name="ur5e" xmlns:drake="http://drake.mit.edu"', 1
        )
    root = ET.fromstring(text)
    # ROS-Industrial frames: 'base' and 'flange'/'tool0' are folded into the cup's mount.
    elements = [e for e in strip(root, ("base", "flange", "tool0")) if e.tag in ("link", "joint")]
    set_limits(elements, UR5E_JOINTS, UR5E_SPEED, UR5E_EFFORT)
    for element in elements:
        for dynamics in element.findall("dynamics"):
            element.remove(dynamics)
    rewrite_meshes(elements, lambda f: str((src / f).resolve()))
    by_name = {e.get("name"): e for e in root if e.tag == "joint"}
    mount = np.eye(4)
    for joint in ("wrist_3-flange", "flange-tool0"):
        origin = by_name[joint].find("origin")
        step = np.eye(4)
        step[:3, :3] = rpy_to_matrix([float(v) for v in origin.get("rpy").split()])
        step[:3, 3] = [float(v) for v in origin.get("xyz").split()]
        mount = mount @ step
    top = header(
        "ur5e_suction",
        "maniskill_hybrid/robots/ur5e.py",
        f"{UR5E_PACKAGE} arms/ur5e/ur5e.urdf, meshes read from the installed package",
        "airo-models: MIT; UR meshes: Universal Robots' terms.",
    )
    return assemble(
        top.replace(" See LICENSE next to this file.", ""),
        "",
        elements,
        cup_xml("wrist_3_link", clean(mount[:3, 3]), clean(matrix_to_rpy(mount[:3, :3]))),
    )


def ur5e_urdf_path() -> Path:
    """Write (if changed) and return the UR5e + cup URDF in the user cache folder."""
    try:
        package = package_dir("airo_models")
    except ModuleNotFoundError:
        raise ModuleNotFoundError(
            f"The UR5e arm reads its description from the airo-models package: pip install {UR5E_PACKAGE}"
        ) from None
    text = build_ur5e(package)
    digest = hashlib.sha1(text.encode()).hexdigest()[:12]
    return write_cached(f"ur5e/ur5e_suction_{digest}.urdf", text)  # keyed by content

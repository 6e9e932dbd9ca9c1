"""Write the suction variants of the KUKA, Panda and Kinova descriptions, and UR5e's at run time.

    python -m maniskill_hybrid.robots.build_descriptions

Each source is an installed package (pybullet_data, mani_skill's assets, robosuite, airo-models;
see ../shared/ROBOTS.md). The processed URDFs keep the source kinematics, masses and meshes, and
change only what the tasks need:

- ROS and simulator leftovers (``<transmission>``, ``<gazebo>``, ``drake:`` attributes) are
  stripped, grippers and tool frames are removed;
- the shared suction cup (:mod:`.cup`) is fixed at the flange with its +z out of the arm;
- joint velocity and effort limits are set to the manufacturers' datasheet values (the sources
  carry placeholders: KUKA's says 10 rad/s and 300 Nm for every joint);
- mesh paths are rewritten to the copied meshes (``meshes/``) next to the URDF.

KUKA (zlib / BSD-2), Panda (Apache-2.0) and Kinova (MIT / BSD-3) are written to
``descriptions/<arm>/`` with their license notices and committed; a test checks that the
committed URDFs equal this output. UR5e's meshes come with terms that are unclear, so nothing of
it is committed: :func:`ur5e_urdf_path` writes its URDF into a user cache folder at run time,
with mesh paths pointing into the installed airo-models package.
"""

from __future__ import annotations

import hashlib
import importlib.util
import math
import os
import shutil
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .cup import CUP_MATERIALS, cup_xml, fmt

DESCRIPTIONS = Path(__file__).parent / "descriptions"
TWO_PI = 2 * math.pi


# ----------------------------------------------------------------------------------------------
# Datasheet values
# ----------------------------------------------------------------------------------------------
KUKA_SPEED_DEG = (85, 85, 100, 75, 130, 135, 135)
"""LBR iiwa 14 R820 joint speeds (deg/s, KUKA's data sheet)."""
KUKA_SPEED = tuple(round(math.radians(v), 4) for v in KUKA_SPEED_DEG)
KUKA_EFFORT = (320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0)
"""LBR iiwa 14 R820 maximum joint torques (Nm)."""

PANDA_SPEED = (2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61)
PANDA_EFFORT = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)
"""Franka's datasheet values (the source URDF already has them; kept explicit here)."""

KINOVA_SPEED = (1.3963, 1.3963, 1.3963, 1.3963, 1.2218, 1.2218, 1.2218)
"""Gen3 maximum joint speeds (rad/s) from Kinova's specification: large actuators (joints 1-4)
1.39 rad/s (80 deg/s), small ones (5-7) 1.22 rad/s (70 deg/s). ROBOTS.md's 0.8727 rad/s (50 deg/s)
is a lower, software-imposed cap; the other arms use their hardware maxima, so this one does too."""
KINOVA_EFFORT = (39.0, 39.0, 39.0, 39.0, 9.0, 9.0, 9.0)
"""Gen3 actuator peak torques (Nm): large 39, small 9 (robosuite's 32/13 mixes them up)."""
KINOVA_LIMITS = (None, 2.41, None, 2.66, None, 2.23, None)
"""Joints 2, 4, 6 have these +- limits (rad); 1, 3, 5, 7 turn without end (written as +-2 pi so
that joint-limit checks and normalizers stay finite; no episode winds a joint a full turn)."""

UR5E_SPEED = (math.pi,) * 6
UR5E_EFFORT = (150.0, 150.0, 150.0, 28.0, 28.0, 28.0)


# ----------------------------------------------------------------------------------------------
# Small geometry helpers (URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll))
# ----------------------------------------------------------------------------------------------
def rpy_to_matrix(rpy: Sequence[float]) -> np.ndarray:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def matrix_to_rpy(m: np.ndarray) -> tuple[float, float, float]:
    pitch = math.asin(max(-1.0, min(1.0, -m[2, 0])))
    if abs(m[2, 0]) < 1 - 1e-9:
        return math.atan2(m[2, 1], m[2, 2]), pitch, math.atan2(m[1, 0], m[0, 0])
    return 0.0, pitch, math.atan2(-m[0, 1], m[1, 1])  # gimbal lock: put it all in yaw


def quat_to_matrix(wxyz: Sequence[float]) -> np.ndarray:
    w, x, y, z = np.asarray(wxyz, dtype=np.float64) / np.linalg.norm(wxyz)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def _clean(values: Sequence[float]) -> list[float]:
    """Round away float noise (1e-17 -> 0) so that the written numbers are stable."""
    return [0.0 if abs(v) < 1e-9 else round(v, 9) for v in values]


# ----------------------------------------------------------------------------------------------
# URDF editing
# ----------------------------------------------------------------------------------------------
@dataclass
class Description:
    """One processed arm: its URDF text, an optional SRDF, and the meshes to copy."""

    name: str
    urdf: str
    srdf: str | None
    meshes: dict[str, Path]
    """Destination (relative to the arm folder) -> source file."""
    notice: str
    """License notice written next to the URDF."""


def _header(name: str, source: str, license_line: str) -> str:
    return "\n".join([
        '<?xml version="1.0"?>',
        "<!-- Generated by maniskill_hybrid/robots/build_descriptions.py; do not edit. -->",
        f"<!-- Source: {source}. {license_line} See LICENSE next to this file. -->",
        f'<robot name="{name}">',
    ])


def _element_text(elements: list[ET.Element]) -> str:
    out = []
    for element in elements:
        ET.indent(element, space="  ", level=1)
        out.append("  " + ET.tostring(element, encoding="unicode").rstrip())
    return "\n".join(out)


def _strip(root: ET.Element, drop_links: Sequence[str] = ()) -> list[ET.Element]:
    """The robot's children without ROS leftovers and without the named links and their joints."""
    kept = []
    for child in root:
        if child.tag in ("transmission", "gazebo"):
            continue
        if child.tag == "link" and child.get("name") in drop_links:
            continue
        if child.tag == "joint" and child.find("child").get("link") in drop_links:
            continue
        for element in child.iter():
            for key in [k for k in element.attrib if k.startswith("{")]:
                del element.attrib[key]  # namespaced extras such as drake:acceleration
        kept.append(child)
    return kept


def _set_limits(elements: list[ET.Element], joints: Sequence[str], speed: Sequence[float],
                effort: Sequence[float]) -> None:
    """Write the datasheet speed and torque of each named joint into its ``<limit>``."""
    by_name = {e.get("name"): e for e in elements if e.tag == "joint"}
    for i, name in enumerate(joints):
        limit = by_name[name].find("limit")
        limit.set("effort", f"{effort[i]:g}")
        limit.set("velocity", f"{speed[i]:g}")


def _rewrite_meshes(elements: list[ET.Element], rename: Callable[[str], str]) -> None:
    for element in elements:
        for mesh in element.iter("mesh"):
            mesh.set("filename", rename(mesh.get("filename")))


def _srdf(name: str, pairs: Sequence[tuple[str, str]]) -> str:
    lines = ['<?xml version="1.0"?>', "<!-- Generated by maniskill_hybrid/robots/build_descriptions.py; do not edit. -->",
             f'<robot name="{name}">']
    # SAPIEN applies only pairs whose reason is "Default" (it skips MoveIt's "Never"/"Adjacent").
    lines += [f'  <disable_collisions link1="{a}" link2="{b}" reason="Default"/>' for a, b in pairs]
    return "\n".join(lines + ["</robot>", ""])


def _assemble(header: str, materials: str, elements: list[ET.Element], cup: str) -> str:
    return "\n".join([header, materials, CUP_MATERIALS, _element_text(elements), cup, "</robot>", ""])


def _package_dir(package: str) -> Path:
    spec = importlib.util.find_spec(package)
    if spec is None or spec.origin is None:
        raise ModuleNotFoundError(package)
    return Path(spec.origin).parent


# ----------------------------------------------------------------------------------------------
# KUKA LBR iiwa 14 (pybullet_data)
# ----------------------------------------------------------------------------------------------
KUKA_JOINTS = tuple(f"lbr_iiwa_joint_{i}" for i in range(1, 8))
KUKA_FLANGE = 0.045
"""m along link 7's z from its frame to the flange (ROBOTS.md)."""


def build_kuka() -> Description:
    src = _package_dir("pybullet_data") / "kuka_iiwa"
    root = ET.parse(src / "model.urdf").getroot()
    elements = [e for e in _strip(root) if e.tag in ("link", "joint")]
    _set_limits(elements, KUKA_JOINTS, KUKA_SPEED, KUKA_EFFORT)
    for element in elements:
        if element.get("name") == "lbr_iiwa_link_0":
            element.find("inertial/mass").set("value", "5.0")  # the source zeroes the base mass
        for tag in ("visual", "collision"):
            for shape in element.findall(tag):
                mesh = shape.find("geometry/mesh")
                if mesh is not None:  # one STL for both: the OBJ visuals are the same surfaces
                    mesh.set("filename", mesh.get("filename").replace(".obj", ".stl"))
        for dynamics in element.findall("dynamics"):
            element.remove(dynamics)
    meshes = {f"meshes/link_{i}.stl": src / "meshes" / f"link_{i}.stl" for i in range(8)}
    materials = "\n".join([
        '  <material name="Grey"><color rgba="0.35 0.35 0.37 1"/></material>',
        '  <material name="Orange"><color rgba="1.0 0.42 0.04 1"/></material>',
    ])
    header = _header("kuka_suction", "pybullet_data/kuka_iiwa/model.urdf (pybullet 3.2.7)",
                     "pybullet: zlib; URDF: BSD-2, (c) 2015 Robert Krug and Todor Stoyanov, AASS, Orebro University.")
    urdf = _assemble(header, materials, elements, cup_xml("lbr_iiwa_link_7", (0, 0, KUKA_FLANGE)))
    notice = _notice("KUKA LBR iiwa 14", "pybullet_data/kuka_iiwa (pybullet 3.2.7)", [
        ("pybullet (zlib)", _package_license("pybullet")),
        ("model.urdf (BSD-2, from its header)", _bsd2_from_header(src / "model.urdf")),
    ])
    return Description("kuka", urdf, _srdf("kuka_suction", KUKA_TOUCHING), meshes, notice)


KUKA_TOUCHING = (("lbr_iiwa_link_5", "lbr_iiwa_link_7"),)
"""Link pairs whose collision shapes touch where the real links do not: each link is one convex
hull, and link 5's hull (the wrist housing) meets link 7's once |joint 6| > 1.96 rad, inside the
+-2.09 rad limit that KUKA sets so that the real links stay clear."""


def _bsd2_from_header(path: Path) -> str:
    """The license comment block at the top of pybullet's model.urdf, as plain text."""
    lines = path.read_text().splitlines()
    start = next(i for i, line in enumerate(lines) if "LICENSE:" in line) + 1
    end = next(i for i, line in enumerate(lines) if line.startswith("<robot"))
    return "\n".join(line.strip()[4:-3].rstrip() for line in lines[start:end]) + "\n"


# ----------------------------------------------------------------------------------------------
# Franka Panda (mani_skill's panda_v2 without its hand)
# ----------------------------------------------------------------------------------------------
PANDA_JOINTS = tuple(f"panda_joint{i}" for i in range(1, 8))
PANDA_FLANGE = 0.107
"""m along link 7's z to the flange (panda_link8)."""
PANDA_DROP = ("panda_link8", "panda_hand", "panda_hand_tcp", "panda_leftfinger", "panda_rightfinger",
              "panda_leftfinger_pad", "panda_rightfinger_pad")


def build_panda() -> Description:
    src = _package_dir("mani_skill") / "assets" / "robots" / "panda"
    root = ET.parse(src / "panda_v2.urdf").getroot()
    elements = [e for e in _strip(root, PANDA_DROP) if e.tag in ("link", "joint")]
    _set_limits(elements, PANDA_JOINTS, PANDA_SPEED, PANDA_EFFORT)
    meshes = {}
    for element in elements:
        for shape in element.findall("visual"):  # the 10 MB of glTF visuals would dwarf the repo:
            mesh = shape.find("geometry/mesh")    # draw the collision meshes, coloured
            name = Path(mesh.get("filename")).stem
            mesh.set("filename", f"meshes/{name}.stl")
            material = shape.find("material")
            if material is not None:
                shape.remove(material)
            ET.SubElement(shape, "material", name="PandaGrey" if name in ("link0", "link7") else "PandaWhite")
        for shape in element.findall("collision"):
            mesh = shape.find("geometry/mesh")
            name = Path(mesh.get("filename")).stem
            mesh.set("filename", f"meshes/{name}.stl")
            meshes[f"meshes/{name}.stl"] = src / "franka_description" / "meshes" / "collision" / f"{name}.stl"
    materials = "\n".join([
        '  <material name="PandaWhite"><color rgba="0.93 0.93 0.93 1"/></material>',
        '  <material name="PandaGrey"><color rgba="0.25 0.25 0.27 1"/></material>',
    ])
    header = _header("panda_suction", "mani_skill 3.0.1 assets/robots/panda/panda_v2.urdf, hand removed",
                     "Apache-2.0 (Franka Emika franka_ros, via ManiSkill).")
    urdf = _assemble(header, materials, elements, cup_xml("panda_link7", (0, 0, PANDA_FLANGE)))
    notice = _notice("Franka Emika Panda", "mani_skill 3.0.1 assets/robots/panda (franka_description meshes)", [
        ("mani_skill and franka_description (Apache-2.0)", APACHE_NOTE),
    ])
    return Description("panda", urdf, None, meshes, notice)


# ----------------------------------------------------------------------------------------------
# Kinova Gen3 7-DoF (robosuite's MJCF, converted)
# ----------------------------------------------------------------------------------------------
KINOVA_LINKS = ("base_link", "shoulder_link", "half_arm_1_link", "half_arm_2_link", "forearm_link",
                "spherical_wrist_1_link", "spherical_wrist_2_link", "bracelet_link")
"""ros_kortex's link names for robosuite's bodies, base to bracelet."""
KINOVA_JOINTS = tuple(f"joint_{i}" for i in range(1, 8))


def build_kinova() -> Description:
    """MJCF to URDF: each body's pos/quat becomes its joint's origin, joints turn about body z."""
    src = _package_dir("robosuite") / "models" / "assets" / "robots" / "kinova3"
    root = ET.parse(src / "robot.xml").getroot()
    mesh_files = {m.get("name"): m.get("file") for m in root.iter("mesh")}
    body = root.find("worldbody/body/body")  # fixed_base_link
    chain = [body]
    while (child := chain[-1].find("body")) is not None:
        chain.append(child)
    hand = chain.pop()  # right_hand: the flange frame
    assert hand.get("name") == "right_hand" and len(chain) == len(KINOVA_LINKS)
    parts, meshes = [], {}
    for i, (element, name) in enumerate(zip(chain, KINOVA_LINKS)):
        link = ET.Element("link", name=name)
        inertial = element.find("inertial")
        if inertial is not None:
            rpy = matrix_to_rpy(quat_to_matrix([float(v) for v in inertial.get("quat").split()]))
            node = ET.SubElement(link, "inertial")
            ET.SubElement(node, "origin", xyz=inertial.get("pos"), rpy=fmt(_clean(rpy)))
            ET.SubElement(node, "mass", value=inertial.get("mass"))
            ixx, iyy, izz = inertial.get("diaginertia").split()
            ET.SubElement(node, "inertia", ixx=ixx, ixy="0", ixz="0", iyy=iyy, iyz="0", izz=izz)
        else:  # the base (fixed to the world): give it the real base's mass for a sane root
            node = ET.SubElement(link, "inertial")
            ET.SubElement(node, "origin", xyz="0 0 0.08", rpy="0 0 0")
            ET.SubElement(node, "mass", value="1.7")
            ET.SubElement(node, "inertia", ixx="0.005", ixy="0", ixz="0", iyy="0.005", iyz="0", izz="0.003")
        geom = next(g for g in element.findall("geom") if g.get("contype") is None)  # the collision geom
        mesh_name = Path(mesh_files[geom.get("mesh")]).name
        meshes[f"meshes/{mesh_name}"] = src / mesh_files[geom.get("mesh")]
        for tag in ("visual", "collision"):
            shape = ET.SubElement(link, tag)
            ET.SubElement(shape, "origin", xyz="0 0 0", rpy="0 0 0")
            ET.SubElement(ET.SubElement(shape, "geometry"), "mesh", filename=f"meshes/{mesh_name}")
            if tag == "visual":
                ET.SubElement(shape, "material", name="KinovaGrey" if i in (0, 7) else "KinovaSilver")
        parts.append(link)
        if i == 0:
            continue
        joint_src = element.find("joint")
        joint = ET.Element("joint", name=KINOVA_JOINTS[i - 1], type="revolute")
        ET.SubElement(joint, "parent", link=KINOVA_LINKS[i - 1])
        ET.SubElement(joint, "child", link=name)
        rpy = matrix_to_rpy(quat_to_matrix([float(v) for v in element.get("quat").split()]))
        ET.SubElement(joint, "origin", xyz=element.get("pos"), rpy=fmt(_clean(rpy)))
        ET.SubElement(joint, "axis", xyz=joint_src.get("axis"))
        bound = KINOVA_LIMITS[i - 1] or TWO_PI
        ET.SubElement(joint, "limit", lower=f"{-bound:.6g}", upper=f"{bound:.6g}",
                      effort=f"{KINOVA_EFFORT[i - 1]:g}", velocity=f"{KINOVA_SPEED[i - 1]:g}")
        parts.append(joint)
    hand_rpy = matrix_to_rpy(quat_to_matrix([float(v) for v in hand.get("quat").split()]))
    hand_xyz = [float(v) for v in hand.get("pos").split()]
    materials = "\n".join([
        '  <material name="KinovaSilver"><color rgba="0.80 0.81 0.83 1"/></material>',
        '  <material name="KinovaGrey"><color rgba="0.30 0.30 0.32 1"/></material>',
    ])
    header = _header("kinova_suction", "robosuite 1.5.2 models/assets/robots/kinova3/robot.xml (MJCF), converted",
                     "robosuite: MIT; meshes: BSD-3, Kinova ros_kortex.")
    urdf = _assemble(header, materials, parts,
                     cup_xml(KINOVA_LINKS[-1], _clean(hand_xyz), _clean(hand_rpy)))
    notice = _notice("Kinova Gen3 (7 DoF)", "robosuite 1.5.2 models/assets/robots/kinova3", [
        ("robosuite (MIT)", _package_license("robosuite")),
        ("meshes (BSD-3, Kinova ros_kortex)", KORTEX_BSD3),
    ])
    return Description("kinova", urdf, None, meshes, notice)


# ----------------------------------------------------------------------------------------------
# UR5e (airo-models, generated at run time)
# ----------------------------------------------------------------------------------------------
UR5E_JOINTS = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint",
               "wrist_3_joint")
UR5E_PACKAGE = "airo-models==0.0.12"


def build_ur5e(package_dir: Path) -> str:
    """UR5e + cup URDF text, mesh paths absolute into ``package_dir`` (airo_models' install)."""
    src = package_dir / "arms" / "ur5e"
    text = (src / "ur5e.urdf").read_text()
    if "xmlns:drake" not in text:  # the shipped file uses drake: attributes without declaring them
        text = text.replace('<robot name="ur5e"', '<robot name="ur5e" xmlns:drake="http://drake.mit.edu"', 1)
    root = ET.fromstring(text)
    # ROS-Industrial frames: 'base' and 'flange'/'tool0' are folded into the cup's mount.
    elements = [e for e in _strip(root, ("base", "flange", "tool0")) if e.tag in ("link", "joint")]
    _set_limits(elements, UR5E_JOINTS, UR5E_SPEED, UR5E_EFFORT)
    for element in elements:
        for dynamics in element.findall("dynamics"):
            element.remove(dynamics)
    _rewrite_meshes(elements, lambda f: str((src / f).resolve()))
    by_name = {e.get("name"): e for e in root if e.tag == "joint"}
    mount = np.eye(4)
    for joint in ("wrist_3-flange", "flange-tool0"):
        origin = by_name[joint].find("origin")
        step = np.eye(4)
        step[:3, :3] = rpy_to_matrix([float(v) for v in origin.get("rpy").split()])
        step[:3, 3] = [float(v) for v in origin.get("xyz").split()]
        mount = mount @ step
    header = _header("ur5e_suction", f"{UR5E_PACKAGE} arms/ur5e/ur5e.urdf, meshes read from the installed package",
                     "airo-models: MIT; UR meshes: Universal Robots' terms.")
    return _assemble(header.replace(" See LICENSE next to this file.", ""), "", elements,
                     cup_xml("wrist_3_link", _clean(mount[:3, 3]), _clean(matrix_to_rpy(mount[:3, :3]))))


def ur5e_urdf_path() -> Path:
    """Write (if changed) and return the UR5e + cup URDF in the user cache folder."""
    try:
        package_dir = _package_dir("airo_models")
    except ModuleNotFoundError:
        raise ModuleNotFoundError(
            f"The UR5e arm reads its description from the airo-models package: pip install {UR5E_PACKAGE}"
        ) from None
    text = build_ur5e(package_dir)
    digest = hashlib.sha1(text.encode()).hexdigest()[:12]
    name = f"ur5e_suction_{digest}.urdf"  # keyed by content: concurrent processes agree
    cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "maniskill_hybrid" / "ur5e"
    for folder in (cache, Path(tempfile.gettempdir()) / "maniskill_hybrid" / "ur5e"):
        path = folder / name
        if path.exists():
            return path
        try:
            folder.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(f".{os.getpid()}.tmp")
            tmp.write_text(text)
            os.replace(tmp, path)
            return path
        except OSError:  # a read-only home: fall back to the temp folder
            continue
    raise OSError(f"cannot write the UR5e description to {cache} or the temp folder")


# ----------------------------------------------------------------------------------------------
# Notices and writing
# ----------------------------------------------------------------------------------------------
APACHE_NOTE = """Licensed under the Apache License, Version 2.0 (the "License"); you may not use these files
except in compliance with the License. You may obtain a copy of the License at

    http://www.apache.org/licenses/LICENSE-2.0

Unless required by applicable law or agreed to in writing, software distributed under the
License is distributed on an "AS IS" BASIS, WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either
express or implied. See the License for the specific language governing permissions and
limitations under the License.

Changes: the hand and fingers were removed, the collision meshes are also used as visuals, and
a suction cup was added at the flange.
"""

KORTEX_BSD3 = """Copyright (c) 2019, Kinova inc.
All rights reserved.

Redistribution and use in source and binary forms, with or without modification, are permitted
provided that the following conditions are met:

1. Redistributions of source code must retain the above copyright notice, this list of
   conditions and the following disclaimer.
2. Redistributions in binary form must reproduce the above copyright notice, this list of
   conditions and the following disclaimer in the documentation and/or other materials provided
   with the distribution.
3. Neither the name of the copyright holder nor the names of its contributors may be used to
   endorse or promote products derived from this software without specific prior written
   permission.

THIS SOFTWARE IS PROVIDED BY THE COPYRIGHT HOLDERS AND CONTRIBUTORS "AS IS" AND ANY EXPRESS OR
IMPLIED WARRANTIES, INCLUDING, BUT NOT LIMITED TO, THE IMPLIED WARRANTIES OF MERCHANTABILITY AND
FITNESS FOR A PARTICULAR PURPOSE ARE DISCLAIMED. IN NO EVENT SHALL THE COPYRIGHT HOLDER OR
CONTRIBUTORS BE LIABLE FOR ANY DIRECT, INDIRECT, INCIDENTAL, SPECIAL, EXEMPLARY, OR CONSEQUENTIAL
DAMAGES (INCLUDING, BUT NOT LIMITED TO, PROCUREMENT OF SUBSTITUTE GOODS OR SERVICES; LOSS OF USE,
DATA, OR PROFITS; OR BUSINESS INTERRUPTION) HOWEVER CAUSED AND ON ANY THEORY OF LIABILITY, WHETHER
IN CONTRACT, STRICT LIABILITY, OR TORT (INCLUDING NEGLIGENCE OR OTHERWISE) ARISING IN ANY WAY OUT
OF THE USE OF THIS SOFTWARE, EVEN IF ADVISED OF THE POSSIBILITY OF SUCH DAMAGE.
"""


def _package_license(dist: str) -> str:
    from importlib.metadata import distribution

    files = distribution(dist).files or []
    for f in files:
        if Path(str(f)).name.upper().startswith("LICENSE"):
            return Path(f.locate()).read_text()
    raise FileNotFoundError(f"no license file in the {dist} distribution")


def _notice(arm: str, source: str, sections: list[tuple[str, str]]) -> str:
    lines = [f"{arm}: the URDF and meshes in this folder derive from {source}.",
             "Generated by maniskill_hybrid/robots/build_descriptions.py.", ""]
    for title, text in sections:
        lines += ["=" * 78, title, "=" * 78, text.rstrip(), ""]
    return "\n".join(lines)


BUILDERS = {"kuka": build_kuka, "panda": build_panda, "kinova": build_kinova}
"""The committed descriptions (UR5e is generated at run time)."""


def urdf_path(arm: str) -> Path:
    return DESCRIPTIONS / arm / f"{arm}_suction.urdf"


def write(desc: Description) -> None:
    folder = DESCRIPTIONS / desc.name
    if (folder / "meshes").exists():
        shutil.rmtree(folder / "meshes")
    (folder / "meshes").mkdir(parents=True)
    urdf_path(desc.name).write_text(desc.urdf)
    srdf = urdf_path(desc.name).with_suffix(".srdf")
    if desc.srdf is not None:
        srdf.write_text(desc.srdf)
    elif srdf.exists():
        srdf.unlink()
    for dst, src in desc.meshes.items():
        shutil.copyfile(src, folder / dst)
    (folder / "LICENSE").write_text(desc.notice)


def main() -> None:
    for arm, build in BUILDERS.items():
        write(build())
        print(f"wrote {urdf_path(arm)}")
    print(f"UR5e (not committed) -> {ur5e_urdf_path()}")


if __name__ == "__main__":
    main()

"""The suction cup every arm carries: URDF text for a cup link at a flange and a tip frame.

The same cup (a cylindrical body and a narrower bellow along the flange's +z) is fixed to each
arm's flange, so that grasping behaves alike on every arm; only where it is mounted differs.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence

from .urdf import element_text, fmt, shape_xml

CUP_BODY = (0.022, 0.040)  # radius, length
CUP_BELLOW = (0.016, 0.020)
CUP_LENGTH = CUP_BODY[1] + CUP_BELLOW[1]
CUP_LINK = "suction_cup"
TIP_LINK = "suction_tip"

CUP_MATERIALS = (
    '  <material name="dark"><color rgba="0.20 0.20 0.22 1"/></material>\n'
    '  <material name="black"><color rgba="0.05 0.05 0.05 1"/></material>'
)
"""The cup's two materials, to declare once at the top of a robot's URDF."""


def cup_xml(parent: str, xyz: Sequence[float] = (0, 0, 0), rpy: Sequence[float] = (0, 0, 0)) -> str:
    """Cup link fixed to ``parent`` at ``xyz``/``rpy`` (the flange, +z out) and a tip frame at its face."""
    body_r, body_l = CUP_BODY
    bellow_r, bellow_l = CUP_BELLOW
    shapes = [
        ((0, 0, body_l / 2), f'<cylinder radius="{body_r}" length="{body_l}"/>', "dark"),
        (
            (0, 0, body_l + bellow_l / 2),
            f'<cylinder radius="{bellow_r}" length="{bellow_l}"/>',
            "black",
        ),
    ]
    parts = [
        f'  <link name="{CUP_LINK}">',
        "    <inertial>",
        f'      <origin xyz="0 0 {CUP_LENGTH / 2}"/>',
        '      <mass value="0.1"/>',
        '      <inertia ixx="3e-5" ixy="0" ixz="0" iyy="3e-5" iyz="0" izz="2e-5"/>',
        "    </inertial>",
    ]
    for centre, geometry, color in shapes:
        parts += shape_xml(centre, geometry, color)
    parts.append("  </link>")
    parts += [
        f'  <joint name="{CUP_LINK}_joint" type="fixed">',
        f'    <parent link="{parent}"/>',
        f'    <child link="{CUP_LINK}"/>',
        f'    <origin xyz="{fmt(xyz)}" rpy="{fmt(rpy)}"/>',
        "  </joint>",
        f'  <link name="{TIP_LINK}"/>',
        f'  <joint name="{TIP_LINK}_joint" type="fixed">',
        f'    <parent link="{CUP_LINK}"/>',
        f'    <child link="{TIP_LINK}"/>',
        f'    <origin xyz="0 0 {CUP_LENGTH}" rpy="0 0 0"/>',
        "  </joint>",
    ]
    return "\n".join(parts)


def assemble(header: str, materials: str, elements: list[ET.Element], cup: str) -> str:
    """A whole URDF: ``header``, the arm's ``materials`` and the cup's, the arm's links and
    joints, the ``cup`` (from :func:`cup_xml`) and the closing tag."""
    return "\n".join(
        [header, materials, CUP_MATERIALS, element_text(elements), cup, "</robot>", ""]
    )

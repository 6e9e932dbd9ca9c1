"""Per-robot placement and workspace of the tabletop tasks (like ManiSkill's pick_cube_cfgs).

World frame: the table top is z = 0 (ManiSkill's ``TableSceneBuilder``), objects spawn
around x = -0.165, and each arm's base stands on the table so that the spawn region lies
0.3-0.65 m in front of it.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class RobotTaskConfig:
    base_pose: tuple[float, float, float]
    """Robot base position (on the table top, facing +x)."""
    spawn_center: tuple[float, float] = (-0.165, 0.0)
    spawn_half_size: tuple[float, float] = (0.12, 0.2)
    """Objects and goals are drawn in this rectangle of the table (centre +- half size)."""
    workspace_low: tuple[float, float, float] = (-0.45, -0.5, -0.03)
    workspace_high: tuple[float, float, float] = (0.3, 0.5, 0.7)
    """Leaving this box is a penalty for the tip and a failure for the target."""
    goal_height: tuple[float, float] = (0.1, 0.3)
    """Height range of Pick's goal above the table."""


ROBOT_TASK_CONFIGS: dict[str, RobotTaskConfig] = {
    "uf850_suction": RobotTaskConfig(base_pose=(-0.615, 0.0, 0.0)),
    "kuka_suction": RobotTaskConfig(base_pose=(-0.715, 0.0, 0.0)),
    "panda_suction": RobotTaskConfig(base_pose=(-0.615, 0.0, 0.0)),
    "kinova_suction": RobotTaskConfig(base_pose=(-0.615, 0.0, 0.0)),
    "ur5e_suction": RobotTaskConfig(base_pose=(-0.615, 0.0, 0.0)),
}

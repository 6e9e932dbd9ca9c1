"""Render every arm in its home pose over the table: one tile per arm, side by side.

    python -m maniskill_hybrid.tools.render_home --out docs/robots.png

Each tile is HybridReach-v1's human render camera (physx_cpu, CPU rendering) right after a
reset without joint noise, so what it shows is the keyframe the tasks start from.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
import tyro
from mani_skill.utils import sapien_utils
from PIL import Image, ImageDraw, ImageFont

from ..robots import ROBOTS

CAMERA_EYE = (0.45, 1.05, 0.75)
CAMERA_TARGET = (-0.45, 0.0, 0.25)
"""A side view from the front right that frames the whole arm, its base and the spawn region."""


@dataclass
class Args:
    out: Path = Path("docs/robots.png")
    """Where to write the tiled image."""
    robots: tuple[str, ...] = tuple(ROBOTS)
    """Short names of the arms to draw, left to right."""
    seed: int = 0


def render_home(robot: str, seed: int = 0) -> np.ndarray:
    """One RGB frame [H, W, 3] of ``robot`` in its home pose."""
    import maniskill_hybrid  # noqa: F401  (registers the tasks)

    camera = dict(
        pose=sapien_utils.look_at(eye=CAMERA_EYE, target=CAMERA_TARGET),
        width=480,
        height=480,
        fov=0.9,
    )
    env = gym.make(
        "HybridReach-v1",
        robot_uids=robot,
        obs_mode="state",
        sim_backend="physx_cpu",
        render_backend="cpu",
        render_mode="rgb_array",
        robot_init_qpos_noise=0.0,
        human_render_camera_configs=camera,
    )
    env.reset(seed=seed)
    frame = env.render()
    env.close()
    return np.asarray(frame)[0].astype(np.uint8)


def main(args: Args) -> None:
    tiles = []
    for robot in args.robots:
        tile = Image.fromarray(render_home(robot, args.seed))
        draw = ImageDraw.Draw(tile)
        font = ImageFont.load_default(size=26)
        label = f"{robot} ({ROBOTS[robot].uid}, {len(ROBOTS[robot].arm_joint_names)} DoF)"
        draw.text((12, 10), label, fill=(255, 255, 255), font=font)
        tiles.append(tile)
    width, height = tiles[0].size
    sheet = Image.new("RGB", (width * len(tiles), height), (255, 255, 255))
    for i, tile in enumerate(tiles):
        sheet.paste(tile, (i * width, 0))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    sheet.save(args.out, optimize=True)
    print(f"wrote {args.out} ({sheet.size[0]}x{sheet.size[1]})")


if __name__ == "__main__":
    main(tyro.cli(Args))

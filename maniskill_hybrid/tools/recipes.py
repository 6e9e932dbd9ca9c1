"""What the object library holds: categories, splits, sources, sizes, looks and physics ranges.

The build (``python -m maniskill_hybrid.tools.build``) turns these recipes into meshes,
convex decompositions and the manifest. Two kinds of recipe:

- :class:`Parametric`: a trimesh shape whose dimensions are drawn per instance from the
  recipe's seeded generator (proportion variants come from the draws);
- :class:`SourceMesh`: a mesh installed with pybullet_data, put in a stable pose and sized,
  then varied by per-axis scale factors (one decomposition serves every variant, as an
  affine map keeps a convex part convex).

The splits are disjoint in category and in look: the train split uses plain colours from
:data:`TRAIN_PALETTE` (plus the source textures of the duck, jenga block and domino), the
unseen split only checker and stripe textures in :data:`UNSEEN_PALETTE` colours.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import trimesh

from . import shapes as S

PARAMETRIC_SOURCE = "trimesh parametric shape (maniskill_hybrid.tools.shapes.{fn})"
PARAMETRIC_LICENSE = "MIT (this project)"
PYBULLET_SOURCE = "pybullet_data 3.2.7 (bullet3 data): {path}"
PYBULLET_LICENSE = "zlib (bullet3 LICENSE.txt, installed as pybullet-3.2.7.dist-info/LICENSE.txt)"

TRAIN_PALETTE: dict[str, tuple[float, float, float]] = {
    "red": (0.80, 0.16, 0.14),
    "orange": (0.93, 0.47, 0.12),
    "yellow": (0.95, 0.80, 0.18),
    "green": (0.22, 0.60, 0.25),
    "blue": (0.17, 0.36, 0.80),
    "white": (0.92, 0.92, 0.90),
    "grey": (0.50, 0.50, 0.52),
    "brown": (0.50, 0.32, 0.18),
}
"""Plain colours of the train split."""
UNSEEN_PALETTE: dict[str, tuple[float, float, float]] = {
    "purple": (0.50, 0.22, 0.72),
    "magenta": (0.85, 0.18, 0.62),
    "pink": (0.98, 0.58, 0.78),
    "cyan": (0.12, 0.78, 0.82),
    "ink": (0.08, 0.08, 0.12),
}
"""Colours of the unseen split's patterns; none is in the train palette."""
UNSEEN_PATTERNS = ("checker", "stripes")
TEXTURE_PERIOD = 0.024
"""m: one period of an unseen pattern on the surface (two checker cells, two stripes)."""

DENSITY_SOLID = (350.0, 900.0)
"""kg/m^3 over the enclosed volume: wood, plastic, dense foam."""
DENSITY_HOLLOW = (100.0, 350.0)
"""kg/m^3 over the convex hull's volume (walls and cavity) of hollow things: mugs, trays."""
FRICTION = (0.4, 1.0)
MIN_MASS = 0.02
"""kg: the lightest object (a 2 cm-thick domino weighs about this)."""


@dataclass(frozen=True)
class Recipe:
    """Fields every recipe shares."""

    category: str
    split: str
    count: int = 3
    density: tuple[float, float] = DENSITY_SOLID
    """kg/m^3, over the mesh's volume (over its convex hull's for DENSITY_HOLLOW)."""
    friction: tuple[float, float] = FRICTION
    hull_vertices: int = 64
    """Vertices per convex part at most (fewer: flatter facets, a ball rolls less)."""


@dataclass(frozen=True)
class Parametric(Recipe):
    make: Callable[[np.random.Generator], trimesh.Trimesh] | None = None
    """Draws one instance's dimensions from the generator and returns its mesh (metres)."""
    fn: str = ""
    """Name of the shapes function, for the manifest's source field."""


@dataclass(frozen=True)
class SourceMesh(Recipe):
    paths: tuple[str, ...] = ()
    """Files under pybullet_data; one base per file (several files: one instance each)."""
    size: tuple[float, ...] = (0.08,)
    """m: the base's largest extent, or its (x, y, z) extents in the chosen pose."""
    size_jitter: float = 0.0
    """Relative spread of the base size between files (blobs)."""
    keep_texture: bool = False
    """Keep the source's own texture (train only); otherwise the split's look is applied."""
    pose: str = "flat_top"
    """"flat_top": among likely stable poses, the one with the largest flat top face;
    "likely": the most likely stable pose; "as_is": the file's own orientation."""
    rotate_z: float = 0.0
    """deg: turn about z after the pose (cosmetic: long side along x)."""


def u(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi))


CM = 0.01

# ---------------------------------------------------------------------------------------------
# Parametric shapes: dimensions in cm drawn per instance
# ---------------------------------------------------------------------------------------------


def _box(r):
    x, y = sorted([u(r, 5, 10), u(r, 4, 8)], reverse=True)
    return S.box(x * CM, y * CM, u(r, 2.5, 6) * CM)


def _cube(r):
    s = u(r, 3.5, 7) * CM
    return S.box(s, s, s)


def _cylinder(r):
    return S.cylinder(u(r, 2.0, 3.5) * CM, u(r, 4, 9) * CM)


def _disc(r):
    return S.cylinder(u(r, 3, 5) * CM, u(r, 1.5, 2.5) * CM, sections=48)


def _capsule(r):
    return S.capsule_lying(u(r, 1.8, 2.8) * CM, u(r, 7, 12) * CM)


def _frustum(r):
    rb = u(r, 2.8, 4.2)
    return S.frustum(rb * CM, rb * u(r, 0.55, 0.8) * CM, u(r, 3.5, 7) * CM)


def _bottle(r):
    return S.bottle(u(r, 2.5, 3.5) * CM, u(r, 9, 13) * CM, u(r, 1.1, 1.5) * CM, u(r, 2.5, 3.5) * CM)


def _bowl(r):
    return S.inverted_bowl(
        u(r, 4.5, 6.5) * CM, u(r, 3, 4.5) * CM, u(r, 0.4, 0.6) * CM, u(r, 1.8, 2.5) * CM
    )


def _tri_prism(r):
    return S.prism(3, u(r, 3, 5) * CM, u(r, 2, 4) * CM, start=np.pi / 2)


def _hex_prism(r):
    return S.prism(6, u(r, 2.5, 4.5) * CM, u(r, 2, 5) * CM)


def _wedge(r):
    length, low = u(r, 7, 11), u(r, 1.5, 2.5)
    high = low + length * np.tan(np.radians(u(r, 10, 18)))
    return S.wedge(length * CM, u(r, 4, 7) * CM, low * CM, high * CM)


def _l_beam(r):
    return S.l_plate(u(r, 7, 11) * CM, u(r, 5, 9) * CM, u(r, 2.2, 3.2) * CM, u(r, 2, 3) * CM)


def _t_beam(r):
    return S.t_plate(u(r, 7, 11) * CM, u(r, 4, 7) * CM, u(r, 2.2, 3.2) * CM, u(r, 2, 3) * CM)


def _u_channel(r):
    return S.u_plate(u(r, 7, 10) * CM, u(r, 5, 8) * CM, u(r, 2.2, 2.8) * CM, u(r, 2, 3) * CM)


def _cross(r):
    return S.cross_plate(u(r, 7, 11) * CM, u(r, 2.4, 3.4) * CM, u(r, 2, 3) * CM)


def _stairs(r):
    return S.stairs(int(r.integers(2, 4)), u(r, 2.2, 3) * CM, u(r, 1.5, 2.5) * CM, u(r, 4, 6) * CM)


def _pyramid(r):
    b = u(r, 5, 8)
    return S.pyramid_frustum(b * CM, b * u(r, 0.4, 0.6) * CM, u(r, 3, 5) * CM)


def _dome(r):
    return S.dome(u(r, 3.5, 5.5) * CM, u(r, 2, 3.5) * CM)


def _star(r):
    outer = u(r, 4, 6)
    return S.star_plate(
        int(r.choice([5, 6])), outer * CM, outer * u(r, 0.45, 0.55) * CM, u(r, 2, 3) * CM
    )


def _gear(r):
    root = u(r, 3, 4.2)
    return S.gear_plate(
        int(r.choice([8, 10, 12])), root * CM, (root + u(r, 0.6, 1.0)) * CM, u(r, 2, 3) * CM
    )


def _arch(r):
    width, height = u(r, 8, 12), u(r, 4, 6)
    opening = min(width * u(r, 0.35, 0.5), 2 * (height - 1.5))
    return S.arch(width * CM, height * CM, u(r, 3.5, 5) * CM, opening * CM)


def _spool(r):
    flange = u(r, 3, 4.5)
    return S.spool(
        flange * CM, flange * u(r, 0.5, 0.65) * CM, u(r, 4.5, 8) * CM, u(r, 0.8, 1.2) * CM
    )


def _crescent(r):
    radius = u(r, 4, 5.5)
    return S.crescent_plate(
        radius * CM, radius * u(r, 0.8, 0.9) * CM, radius * u(r, 0.55, 0.75) * CM, u(r, 2, 3) * CM
    )


def _p(category, split, make, fn, **kw) -> Parametric:
    return Parametric(category=category, split=split, make=make, fn=fn, **kw)


def _m(category, split, *paths, **kw) -> SourceMesh:
    return SourceMesh(category=category, split=split, paths=paths, **kw)


RECIPES: tuple[Recipe, ...] = (
    # ----------------------------------------------------------------------------- train
    _p("box", "train", _box, "box"),
    _p("cube", "train", _cube, "box"),
    _p("cylinder", "train", _cylinder, "cylinder"),
    _p("disc", "train", _disc, "cylinder"),
    _p("capsule", "train", _capsule, "capsule_lying", friction=(0.5, 1.1)),
    _p("frustum", "train", _frustum, "frustum"),
    _p("bottle", "train", _bottle, "bottle", density=DENSITY_HOLLOW),
    _p("bowl", "train", _bowl, "inverted_bowl"),
    _p("triangular_prism", "train", _tri_prism, "prism"),
    _p("hexagonal_prism", "train", _hex_prism, "prism"),
    _p("wedge", "train", _wedge, "wedge"),
    _p("l_beam", "train", _l_beam, "l_plate"),
    _p("t_beam", "train", _t_beam, "t_plate"),
    _p("u_channel", "train", _u_channel, "u_plate"),
    _p("cross", "train", _cross, "cross_plate"),
    _p("stairs", "train", _stairs, "stairs"),
    _p("pyramid", "train", _pyramid, "pyramid_frustum"),
    _p("dome", "train", _dome, "dome"),
    _m(
        "duck",
        "train",
        "duck.obj",
        size=(0.085,),
        keep_texture=True,
        pose="likely",
        friction=(0.6, 1.2),
    ),
    _m("bunny", "train", "bunny.obj", size=(0.085,), pose="likely"),
    _m("mug", "train", "objects/mug.obj", size=(0.10,), density=DENSITY_HOLLOW),
    _m(
        "soccer_ball",
        "train",
        "soccerball.obj",
        size=(0.07,),
        pose="likely",
        density=DENSITY_HOLLOW,
        friction=(0.6, 1.2),
        hull_vertices=32,
    ),
    _m("lego", "train", "lego/lego.obj", size=(0.064,), friction=(0.3, 0.8)),
    _m(
        "jenga",
        "train",
        "jenga/jenga.obj",
        size=(0.075, 0.025, 0.015),
        pose="as_is",
        friction=(0.35, 0.8),
    ),
    _m(
        "domino",
        "train",
        "domino/domino.obj",
        size=(0.05, 0.025, 0.01),
        keep_texture=True,
        friction=(0.35, 0.8),
    ),
    _m(
        "blob",
        "train",
        *(f"random_urdfs/{k:03d}/{k:03d}.obj" for k in (3, 13, 28, 40, 55, 66)),
        count=1,
        size=(0.09,),
        size_jitter=0.12,
    ),
    # ----------------------------------------------------------------------------- unseen
    _p("star", "unseen", _star, "star_plate"),
    _p("gear", "unseen", _gear, "gear_plate"),
    _p("arch", "unseen", _arch, "arch"),
    _p("spool", "unseen", _spool, "spool"),
    _p("crescent", "unseen", _crescent, "crescent_plate"),
    _m("teddy", "unseen", "teddy2_VHACD_CHs.obj", size=(0.10,), pose="likely", friction=(0.7, 1.2)),
    _m("torus", "unseen", "torus/torus_textured.obj", size=(0.09,), pose="likely"),
    _m("shape_sorter", "unseen", "toys/shape_sorter.obj", size=(0.075,), density=DENSITY_HOLLOW),
    _m(
        "concave_box",
        "unseen",
        "toys/concave_box.obj",
        size=(0.11, 0.11, 0.03),
        density=DENSITY_HOLLOW,
    ),
    _m("tray", "unseen", "tray/tray_textured.obj", size=(0.14,), density=DENSITY_HOLLOW),
)

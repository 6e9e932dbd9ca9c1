"""What an object is, and the train / unseen catalogs the tasks draw from.

An :class:`ObjectSpec` knows how to add its collision and visual shapes to a SAPIEN actor
builder and how to give a surface sample (points and outward normals) for the suction gate
and the distance-based rewards. Objects are stored in a canonical pose: origin at the centre
of the bounding box, resting on their bottom face (so the rest height is half the z extent).
"""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import sapien
import trimesh

SPLITS = ("train", "unseen")
MAX_OBJECT_MASS = 0.6
"""kg: the heaviest object any catalog may ask for (the suction test lifts this)."""
SURFACE_POINTS = 2048
ASSET_ROOT = Path(__file__).resolve().parent.parent / "assets" / "objects"
MANIFEST = ASSET_ROOT / "manifest.json"


class AssetError(RuntimeError):
    """A missing or unreadable object asset; the message names the file."""


@dataclass(frozen=True)
class ObjectSpec:
    """One object instance: shape, look and the ranges its physics is drawn from."""

    name: str
    category: str
    split: str
    kind: str
    """"box", "cylinder" (primitives) or "mesh" (visual + convex parts on disk)."""
    dims: tuple[float, ...] = ()
    """box: half sizes (x, y, z); cylinder: (radius, half height)."""
    color: tuple[float, float, float, float] = (0.8, 0.3, 0.2, 1.0)
    mass_range: tuple[float, float] = (0.05, 0.3)
    friction_range: tuple[float, float] = (0.5, 1.0)
    visual_file: str | None = None
    collision_file: str | None = None
    scale: float = 1.0
    source: str = "procedural"
    license: str = "MIT (this project)"
    extra: dict = field(default_factory=dict, compare=False, hash=False)

    def __post_init__(self):
        if self.split not in SPLITS:
            raise ValueError(f"Object {self.name!r}: unknown split {self.split!r}; allowed: {SPLITS}")
        if self.kind not in ("box", "cylinder", "mesh"):
            raise ValueError(f"Object {self.name!r}: unknown kind {self.kind!r}; allowed: box, cylinder, mesh")
        if not (0 < self.mass_range[0] <= self.mass_range[1] <= MAX_OBJECT_MASS):
            raise ValueError(f"Object {self.name!r}: mass range {self.mass_range} outside (0, {MAX_OBJECT_MASS}] kg")

    # -- geometry ---------------------------------------------------------------------------
    def mesh(self) -> trimesh.Trimesh:
        """The object's surface in its canonical pose (centred, resting on its bottom)."""
        return _mesh(self)

    @property
    def half_extents(self) -> np.ndarray:
        return np.asarray(self.mesh().extents, dtype=np.float32) / 2

    def surface_sample(self, count: int = SURFACE_POINTS, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """``count`` surface points and their outward unit normals, both [count, 3] float32."""
        return _surface_sample(self, count, seed)

    # -- building ---------------------------------------------------------------------------
    def add_shapes(self, builder, material: sapien.physx.PhysxMaterial, density: float = 500.0) -> None:
        """Add collision and visual shapes to a ManiSkill/SAPIEN actor builder."""
        render = sapien.render.RenderMaterial(base_color=list(self.color), roughness=0.6, metallic=0.0)
        if self.kind == "box":
            half = list(self.dims)
            builder.add_box_collision(half_size=half, material=material, density=density)
            builder.add_box_visual(half_size=half, material=render)
        elif self.kind == "cylinder":
            radius, half_h = self.dims
            # SAPIEN cylinders run along x; turn them upright.
            upright = sapien.Pose(q=[0.7071068, 0, 0.7071068, 0])
            builder.add_cylinder_collision(upright, radius=radius, half_length=half_h, material=material, density=density)
            builder.add_cylinder_visual(upright, radius=radius, half_length=half_h, material=render)
        else:
            collision = self._asset_path(self.collision_file)
            visual = self._asset_path(self.visual_file)
            builder.add_multiple_convex_collisions_from_file(
                str(collision), scale=[self.scale] * 3, material=material, density=density, decomposition="none"
            )
            builder.add_visual_from_file(str(visual), scale=[self.scale] * 3, material=None)

    def _asset_path(self, relative: str | None) -> Path:
        if relative is None:
            raise AssetError(f"Object {self.name!r} is a mesh without a file entry in {MANIFEST}")
        path = ASSET_ROOT / relative
        if not path.is_file():
            raise AssetError(f"Object {self.name!r}: asset file missing: {path}")
        return path


@functools.cache
def _mesh(spec: ObjectSpec) -> trimesh.Trimesh:
    if spec.kind == "box":
        return trimesh.creation.box(extents=[2 * d for d in spec.dims])
    if spec.kind == "cylinder":
        radius, half_h = spec.dims
        return trimesh.creation.cylinder(radius=radius, height=2 * half_h, sections=48)
    path = spec._asset_path(spec.visual_file)
    try:
        mesh = trimesh.load(path, force="mesh")
    except Exception as err:  # trimesh raises many types for a corrupt file
        raise AssetError(f"Object {spec.name!r}: cannot read mesh {path}: {err}") from err
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise AssetError(f"Object {spec.name!r}: mesh {path} has no triangles")
    mesh.apply_scale(spec.scale)
    return mesh


@functools.cache
def _surface_sample(spec: ObjectSpec, count: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    mesh = spec.mesh()
    points, face_idx = trimesh.sample.sample_surface_even(mesh, count, seed=seed)
    if len(points) < count:  # even sampling may return fewer; top up uniformly
        extra, extra_idx = trimesh.sample.sample_surface(mesh, count - len(points), seed=seed + 1)
        points = np.concatenate([points, extra])
        face_idx = np.concatenate([face_idx, extra_idx])
    normals = mesh.face_normals[face_idx]
    return points.astype(np.float32), normals.astype(np.float32)


# ---------------------------------------------------------------------------------------------
# Catalogs
# ---------------------------------------------------------------------------------------------
def _procedural_catalog() -> list[ObjectSpec]:
    """Primitive shapes, used when no mesh library is installed under assets/objects."""
    train_colors = [(0.85, 0.25, 0.2, 1), (0.2, 0.45, 0.85, 1), (0.95, 0.75, 0.15, 1), (0.25, 0.7, 0.3, 1)]
    unseen_colors = [(0.6, 0.2, 0.7, 1), (0.1, 0.75, 0.75, 1)]
    specs = [
        ObjectSpec("cube_4cm", "cube", "train", "box", (0.02, 0.02, 0.02), train_colors[0]),
        ObjectSpec("cube_5cm", "cube", "train", "box", (0.025, 0.025, 0.025), train_colors[1]),
        ObjectSpec("flat_box", "box", "train", "box", (0.045, 0.03, 0.015), train_colors[2]),
        ObjectSpec("tall_box", "box", "train", "box", (0.02, 0.03, 0.04), train_colors[3]),
        ObjectSpec("can", "cylinder", "train", "cylinder", (0.025, 0.035), train_colors[0]),
        ObjectSpec("puck", "cylinder", "train", "cylinder", (0.035, 0.0125), train_colors[1]),
        ObjectSpec("slab", "slab", "unseen", "box", (0.05, 0.04, 0.01), unseen_colors[0]),
        ObjectSpec("drum", "drum", "unseen", "cylinder", (0.04, 0.03), unseen_colors[1]),
    ]
    return specs


def _manifest_catalog() -> list[ObjectSpec] | None:
    if not MANIFEST.is_file():
        return None
    try:
        data = json.loads(MANIFEST.read_text())
    except json.JSONDecodeError as err:
        raise AssetError(f"Object manifest {MANIFEST} is not valid JSON: {err}") from err
    specs = []
    for entry in data.get("objects", []):
        specs.append(
            ObjectSpec(
                name=entry["name"],
                category=entry["category"],
                split=entry["split"],
                kind="mesh",
                color=tuple(entry.get("color", (0.7, 0.7, 0.7, 1.0))),
                mass_range=tuple(entry["mass_range"]),
                friction_range=tuple(entry["friction_range"]),
                visual_file=entry["visual"],
                collision_file=entry["collision"],
                scale=float(entry.get("scale", 1.0)),
                source=entry.get("source", ""),
                license=entry.get("license", ""),
            )
        )
    return specs


@functools.cache
def full_catalog() -> tuple[ObjectSpec, ...]:
    """Every object: the committed mesh library when present, else the procedural shapes."""
    specs = _manifest_catalog()
    return tuple(specs if specs else _procedural_catalog())


def load_catalog(split: str) -> list[ObjectSpec]:
    """The objects of one split; an unknown split raises naming the allowed ones."""
    if split not in SPLITS:
        raise ValueError(f"Unknown object_split {split!r}; allowed: {', '.join(SPLITS)}")
    specs = [s for s in full_catalog() if s.split == split]
    if not specs:
        raise AssetError(f"No objects in split {split!r} of the catalog")
    return specs

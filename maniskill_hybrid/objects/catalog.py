"""What an object is, and the train / unseen catalogs the tasks draw from.

The catalog is the committed object library under ``maniskill_hybrid/assets/objects``
(``assets/objects`` at the repository root is a link to it): a ``manifest.json`` naming, for
every object, a visual mesh (``.glb`` with its own colour or texture) and its convex
decomposition (``.collision.ply``, one connected component per convex part, made offline by
coacd; see :mod:`maniskill_hybrid.tools.build`). Nothing runs coacd at load time.

An :class:`ObjectSpec` adds its collision and visual shapes to a SAPIEN actor builder and
gives a surface sample (points and outward normals) for the suction gate and the
distance-based rewards. Objects are stored in a canonical pose: origin at the centre of the
bounding box, resting on a stable face (z up), so the rest height is half the z extent.
"""

from __future__ import annotations

import functools
import json
import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import sapien
import trimesh

SPLITS = ("train", "unseen")
MAX_OBJECT_MASS = 0.6
"""kg: the heaviest object any catalog may ask for (the suction test lifts this)."""
MIN_SIZE, MAX_SIZE = 0.03, 0.15
"""m: the largest extent of every object lies in this range (sized for the table)."""
SURFACE_POINTS = 2048
ASSET_ROOT = Path(__file__).resolve().parent.parent / "assets" / "objects"
MANIFEST = ASSET_ROOT / "manifest.json"
REQUIRED_FIELDS = (
    "name",
    "category",
    "split",
    "visual",
    "collision",
    "mass_range",
    "friction_range",
)


class AssetError(RuntimeError):
    """A missing or unreadable object asset; the message names the file."""


@dataclass(frozen=True)
class ObjectSpec:
    """One object instance: its files, look and the ranges its physics is drawn from."""

    name: str
    category: str
    split: str
    visual_file: str
    """Visual mesh, relative to ``root``."""
    collision_file: str
    """Convex parts (one connected component each), relative to ``root``."""
    mass_range: tuple[float, float] = (0.05, 0.3)
    friction_range: tuple[float, float] = (0.5, 1.0)
    color: tuple[float, float, float, float] = (0.7, 0.7, 0.7, 1.0)
    """Used only when the visual file has no material of its own."""
    visual_has_material: bool = True
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    n_parts: int | None = None
    """Convex parts in the collision file, when the manifest records it (checked at build)."""
    size: tuple[float, float, float] | None = None
    """m: extents as recorded in the manifest."""
    rest_height: float | None = None
    """m: height of the origin above the table when the collision parts rest on it (within a
    millimetre of half the z extent); None: half the z extent plus a millimetre."""
    source: str = ""
    license: str = ""
    root: str = str(ASSET_ROOT)
    look: dict = field(default_factory=dict, compare=False, hash=False)

    def __post_init__(self):
        if self.split not in SPLITS:
            raise ValueError(
                f"Object {self.name!r}: unknown split {self.split!r}; allowed: {SPLITS}"
            )
        if not (0 < self.mass_range[0] <= self.mass_range[1] <= MAX_OBJECT_MASS):
            raise ValueError(
                f"Object {self.name!r}: mass range {self.mass_range} outside (0, {MAX_OBJECT_MASS}] kg"
            )
        if not (0 < self.friction_range[0] <= self.friction_range[1]):
            raise ValueError(f"Object {self.name!r}: bad friction range {self.friction_range}")

    # -- files ------------------------------------------------------------------------------
    @property
    def visual_path(self) -> Path:
        return self._asset_path(self.visual_file)

    @property
    def collision_path(self) -> Path:
        return self._asset_path(self.collision_file)

    def _asset_path(self, relative: str) -> Path:
        path = Path(self.root) / relative
        if not path.is_file():
            raise AssetError(f"Object {self.name!r}: asset file missing: {path}")
        return path

    # -- geometry ---------------------------------------------------------------------------
    def mesh(self) -> trimesh.Trimesh:
        """The object's surface in its canonical pose (centred, resting on its bottom)."""
        return _mesh(self)

    @property
    def half_extents(self) -> np.ndarray:
        return np.asarray(self.mesh().extents, dtype=np.float32) / 2

    def surface_sample(
        self, count: int = SURFACE_POINTS, seed: int = 0
    ) -> tuple[np.ndarray, np.ndarray]:
        """``count`` surface points and their outward unit normals, both [count, 3] float32."""
        return _surface_sample(self, count, seed)

    # -- building ---------------------------------------------------------------------------
    def add_shapes(
        self, builder, material: sapien.physx.PhysxMaterial, density: float = 500.0
    ) -> None:
        """Add the convex parts (as they are on disk) and the visual mesh to an actor builder."""
        scale = list(self.scale)
        builder.add_multiple_convex_collisions_from_file(
            str(self.collision_path),
            scale=scale,
            material=material,
            density=density,
            decomposition="none",
        )
        render = None
        if not self.visual_has_material:
            render = sapien.render.RenderMaterial(
                base_color=list(self.color), roughness=0.6, metallic=0.0
            )
        builder.add_visual_from_file(str(self.visual_path), scale=scale, material=render)

    def check_built(self, body) -> None:
        """Raise unless a built body got the collision shapes its file holds.

        SAPIEN skips a collision file it cannot cook without a word (and a failed coacd run
        leaves an empty one), which would give an object that falls through the table.
        """
        count = len(body.get_collision_shapes())
        if count == 0:
            raise AssetError(
                f"Object {self.name!r} built with no collision shapes from {self.collision_path}"
            )
        if self.n_parts is not None and count != self.n_parts:
            raise AssetError(
                f"Object {self.name!r}: {self.collision_path} gave {count} convex shapes, the manifest says {self.n_parts}"
            )


@functools.cache
def _mesh(spec: ObjectSpec) -> trimesh.Trimesh:
    path = spec.visual_path
    try:
        mesh = trimesh.load(path, force="mesh")
    except Exception as err:  # trimesh raises many types for a corrupt file
        raise AssetError(f"Object {spec.name!r}: cannot read mesh {path}: {err}") from err
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise AssetError(f"Object {spec.name!r}: mesh {path} has no triangles")
    if tuple(spec.scale) != (1.0, 1.0, 1.0):
        mesh.apply_scale(np.asarray(spec.scale))
    return mesh


@functools.cache
def _surface_sample(spec: ObjectSpec, count: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    mesh = spec.mesh()
    log = logging.getLogger("trimesh")
    level = log.level
    log.setLevel(logging.ERROR)  # it warns when it returns fewer points: they are topped up below
    try:
        points, face_idx = trimesh.sample.sample_surface_even(mesh, count, seed=seed)
    finally:
        log.setLevel(level)
    if len(points) < count:  # even sampling may return fewer; top up uniformly
        extra, extra_idx = trimesh.sample.sample_surface(mesh, count - len(points), seed=seed + 1)
        points = np.concatenate([points, extra])
        face_idx = np.concatenate([face_idx, extra_idx])
    normals = mesh.face_normals[face_idx]
    return points.astype(np.float32), normals.astype(np.float32)


# ---------------------------------------------------------------------------------------------
# Catalogs
# ---------------------------------------------------------------------------------------------
def load_manifest(path: Path = MANIFEST) -> list[ObjectSpec]:
    """Every object a manifest lists; a missing or malformed manifest or file raises AssetError."""
    path = Path(path)
    if not path.is_file():
        raise AssetError(
            f"Object manifest missing: {path}. The library ships with the package; rebuild it with "
            "`python -m maniskill_hybrid.tools.build` (needs the [assets] extra)."
        )
    try:
        data = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise AssetError(f"Object manifest {path} is not valid JSON: {err}") from err
    if not isinstance(data, dict) or not isinstance(data.get("objects"), list):
        raise AssetError(f"Object manifest {path} has no 'objects' list")
    specs, names = [], set()
    for i, entry in enumerate(data["objects"]):
        missing = [key for key in REQUIRED_FIELDS if key not in entry]
        if missing:
            raise AssetError(
                f"Object manifest {path}: entry {i} ({entry.get('name', '?')}) lacks {missing}"
            )
        if entry["name"] in names:
            raise AssetError(f"Object manifest {path}: duplicate object name {entry['name']!r}")
        names.add(entry["name"])
        scale = entry.get("scale", 1.0)
        scale = tuple(float(s) for s in (scale if isinstance(scale, list | tuple) else [scale] * 3))
        try:
            spec = ObjectSpec(
                name=entry["name"],
                category=entry["category"],
                split=entry["split"],
                visual_file=entry["visual"],
                collision_file=entry["collision"],
                mass_range=tuple(entry["mass_range"]),
                friction_range=tuple(entry["friction_range"]),
                color=tuple(entry.get("color", (0.7, 0.7, 0.7, 1.0))),
                visual_has_material=bool(entry.get("visual_has_material", True)),
                scale=scale,
                n_parts=entry.get("n_parts"),
                size=tuple(entry["size"]) if "size" in entry else None,
                rest_height=entry.get("rest_height"),
                source=entry.get("source", ""),
                license=entry.get("license", ""),
                root=str(path.parent),
                look=entry.get("look", {}),
            )
        except (TypeError, ValueError) as err:
            raise AssetError(f"Object manifest {path}: entry {i} ({entry['name']}): {err}") from err
        spec.visual_path, spec.collision_path  # noqa: B018  (raise now, naming a missing file)
        specs.append(spec)
    return specs


@functools.cache
def full_catalog() -> tuple[ObjectSpec, ...]:
    """Every object of the committed library."""
    return tuple(load_manifest(MANIFEST))


def load_catalog(split: str) -> list[ObjectSpec]:
    """The objects of one split; an unknown split raises naming the allowed ones."""
    if split not in SPLITS:
        raise ValueError(f"Unknown object_split {split!r}; allowed: {', '.join(SPLITS)}")
    specs = [s for s in full_catalog() if s.split == split]
    if not specs:
        raise AssetError(f"No objects in split {split!r} of {MANIFEST}")
    return specs

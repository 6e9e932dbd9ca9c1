"""Build the object library from installed sources: meshes, coacd parts, manifest, contact sheets.

    python -m maniskill_hybrid.tools.build            # everything, seed 0
    python -m maniskill_hybrid.tools.build --only mug torus   # rebuild two categories

Needs the ``assets`` extra (coacd 1.0.14, pybullet 3.2.7 for pybullet_data). Deterministic
for a seed: every recipe draws from its own generator (seed, category), coacd is seeded, and
files are written in a fixed order, so a partial rebuild reproduces the full build's files.
coacd is slow (seconds to a minute per concave mesh here), so finished decompositions are
cached by a hash of the mesh and the parameters (``--cache``; ``--no-cache`` recomputes).

Each instance is written as ``<split>/<category>/<name>.glb`` (visual: geometry, normals,
UVs and its own material) and ``<name>.collision.ply`` (the convex parts, one connected
component each, which ``add_multiple_convex_collisions_from_file(decomposition="none")``
loads as one convex shape each), plus its entry in ``manifest.json``.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
import zlib
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path

import numpy as np
import trimesh
import tyro
from PIL import Image
from tqdm import tqdm
from trimesh.visual.material import PBRMaterial

from ..objects.catalog import ASSET_ROOT, MAX_OBJECT_MASS, MAX_SIZE, MIN_SIZE, SPLITS
from .recipes import (
    DENSITY_HOLLOW,
    MIN_MASS,
    PARAMETRIC_LICENSE,
    PARAMETRIC_SOURCE,
    PYBULLET_LICENSE,
    PYBULLET_SOURCE,
    RECIPES,
    TEXTURE_PERIOD,
    TRAIN_PALETTE,
    UNSEEN_PALETTE,
    UNSEEN_PATTERNS,
    Parametric,
    Recipe,
    SourceMesh,
)

COACD_PARAMETRIC = dict(
    threshold=0.05, max_convex_hull=12, preprocess_mode="off", mcts_iterations=100, seed=0
)
"""Generated shapes are watertight: no remeshing, so flat faces stay exact."""
COACD_SOURCE = dict(
    threshold=0.07, max_convex_hull=12, preprocess_resolution=50, mcts_iterations=100, seed=0
)
"""Downloaded-style meshes (open, several shells): coacd remeshes them first (manifold)."""
TEXTURE_PIXELS = 64
SOURCE_TEXTURE_MAX = 256
"""px: source textures are shrunk to this (the library stays small)."""
SETTLE_MARGIN = 0.003
"""m: the centre of mass projects at least this far inside the face an object rests on."""
MAX_VISUAL_FLOAT = 0.001
"""m: how far the collision parts may reach below the visual mesh."""
SETTLE_DROP = 0.004
"""m: height the check drops start from."""
SETTLE_SPIN = 0.6
"""rad/s: the nudge of the check drops."""
REST_FACE_BAND = 1e-4
"""m: a part's vertices this close to its lowest point (its bottom face) are kept when it is
simplified."""
HULL_MERGE_DISTANCE = 2e-4
"""m: facets of a part closer than this to coplanar are merged."""
MAX_VISUAL_FACES = 4000
"""Plain-coloured source meshes above this are decimated (vertex clustering)."""


@dataclass
class Args:
    """Regenerate maniskill_hybrid/assets/objects from pybullet_data and trimesh shapes."""

    seed: int = 0
    out: Path = ASSET_ROOT
    """Asset root to write (manifest.json, train/, unseen/, train.png, unseen.png)."""
    only: tuple[str, ...] = ()
    """Rebuild only these categories; the others are kept from the existing manifest."""
    jobs: int = 1
    """coacd processes to run at once."""
    cache: Path = (
        Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))
        / "maniskill_hybrid"
        / "coacd"
    )
    no_cache: bool = False
    """Recompute every decomposition."""
    sheet: bool = True
    """Render the contact sheets train.png and unseen.png."""


# ---------------------------------------------------------------------------------------------
# One instance, before it is written
# ---------------------------------------------------------------------------------------------
@dataclass
class Base:
    """A mesh in its canonical pose, decomposed once, and the scale factors of its instances."""

    recipe: Recipe
    geometry: trimesh.Trimesh
    """Merged, centred on its bounding box, resting on its bottom (z up), metres."""
    source: str
    license: str
    scales: list[np.ndarray]
    textured: trimesh.Trimesh | None = None
    """The source's own textured mesh, same frame (keep_texture recipes)."""
    coacd: dict = field(default_factory=dict)
    parts: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)


def recipe_rng(seed: int, category: str) -> np.random.Generator:
    return np.random.default_rng([seed, zlib.crc32(category.encode())])


def centre(mesh: trimesh.Trimesh) -> np.ndarray:
    """Translation that puts the bounding-box centre at the origin."""
    return -(mesh.bounds[0] + mesh.bounds[1]) / 2


def bases_of(recipe: Recipe, rng: np.random.Generator) -> list[Base]:
    if isinstance(recipe, Parametric):
        bases = []
        for _ in range(recipe.count):
            mesh = recipe.make(rng)
            mesh.apply_translation(centre(mesh))
            bases.append(
                Base(
                    recipe,
                    mesh,
                    PARAMETRIC_SOURCE.format(fn=recipe.fn),
                    PARAMETRIC_LICENSE,
                    [np.ones(3)],
                    coacd=dict(COACD_PARAMETRIC),
                )
            )
        return bases
    assert isinstance(recipe, SourceMesh)
    bases = []
    for path in recipe.paths:
        geometry, textured = load_source(path, recipe.keep_texture)
        transform = pose_transform(geometry, recipe.pose)
        for mesh in (geometry, textured):
            if mesh is not None:
                mesh.apply_transform(transform)
        size = np.asarray(recipe.size, dtype=np.float64)
        if recipe.size_jitter:
            size = size * (1 + rng.uniform(-recipe.size_jitter, recipe.size_jitter))
        factor = (
            size / geometry.extents
            if len(size) == 3
            else np.full(3, size[0] / geometry.extents.max())
        )
        shift = centre(geometry)
        for mesh in (geometry, textured):
            if mesh is not None:
                mesh.apply_translation(shift)
                mesh.apply_scale(factor)
        params = dict(
            COACD_SOURCE,
            preprocess_mode="off" if geometry.is_watertight and geometry.body_count == 1 else "on",
        )
        bases.append(
            Base(
                recipe,
                geometry,
                PYBULLET_SOURCE.format(path=path),
                PYBULLET_LICENSE,
                variant_scales(recipe.count, rng, geometry.extents),
                textured,
                coacd=params,
            )
        )
    return bases


def variant_scales(count: int, rng: np.random.Generator, extents: np.ndarray) -> list[np.ndarray]:
    """Per-axis factors: the base itself, a smaller copy, then proportion variants."""
    scales = [np.ones(3)]
    while len(scales) < count:
        if len(scales) == 1:
            s = np.full(3, rng.uniform(0.75, 0.85))
        else:
            s = rng.uniform(0.9, 1.1) * (1 + rng.uniform(-0.2, 0.2, 3))
        # keep inside the table-top size range
        s *= min(1.0, MAX_SIZE / float((extents * s).max()))
        s *= max(1.0, MIN_SIZE / float((extents * s).max()))
        scales.append(s)
    return scales


# ---------------------------------------------------------------------------------------------
# Source meshes
# ---------------------------------------------------------------------------------------------
def pybullet_path(relative: str) -> Path:
    import pybullet_data

    path = Path(pybullet_data.getDataPath()) / relative
    if not path.is_file():
        raise FileNotFoundError(f"pybullet_data file missing: {path} (pip install pybullet==3.2.7)")
    return path


def load_source(
    relative: str, keep_texture: bool
) -> tuple[trimesh.Trimesh, trimesh.Trimesh | None]:
    """(geometry merged across UV seams, textured mesh or None), in the file's frame."""
    path = pybullet_path(relative)
    loaded = trimesh.load(path, force="mesh", process=False)
    geometry = trimesh.Trimesh(loaded.vertices.copy(), loaded.faces.copy(), process=True)
    geometry.merge_vertices(merge_tex=True, merge_norm=True)
    geometry.update_faces(geometry.nondegenerate_faces())
    geometry.remove_unreferenced_vertices()
    if geometry.is_watertight and geometry.volume < 0:
        geometry.invert()
    textured = None
    if keep_texture:
        textured = trimesh.Trimesh(
            loaded.vertices.copy(), loaded.faces.copy(), visual=loaded.visual.copy(), process=False
        )
        image = getattr(textured.visual.material, "image", None)
        if image is None:
            raise ValueError(f"{path}: keep_texture set but the mesh has no texture image")
        if max(image.size) > SOURCE_TEXTURE_MAX:
            image = image.copy()
            image.thumbnail((SOURCE_TEXTURE_MAX, SOURCE_TEXTURE_MAX))
        textured.visual = trimesh.visual.TextureVisuals(
            uv=textured.visual.uv,
            material=PBRMaterial(
                baseColorTexture=image.convert("RGB"), metallicFactor=0.0, roughnessFactor=0.7
            ),
        )
    return geometry, textured


def top_flat_area(mesh: trimesh.Trimesh) -> float:
    """Area of upward faces near the top: where a suction cup coming from above can seal."""
    z = mesh.triangles_center[:, 2]
    near_top = z >= mesh.bounds[1, 2] - 0.12 * mesh.extents[2]
    return float(mesh.area_faces[(mesh.face_normals[:, 2] > 0.97) & near_top].sum())


def pose_transform(mesh: trimesh.Trimesh, mode: str) -> np.ndarray:
    """A stable resting pose (z up), turned so the footprint's long side lies along x."""
    if mode == "as_is":
        pose = np.eye(4)
    else:
        com = mesh.center_mass if mesh.is_watertight else mesh.convex_hull.center_mass
        transforms, probs = trimesh.poses.compute_stable_poses(mesh, center_mass=com)
        pose = transforms[0]
        if mode == "flat_top":
            best = -1.0
            for transform, prob in zip(transforms, probs):
                if prob < 0.05:
                    continue
                posed = mesh.copy()
                posed.apply_transform(transform)
                area = top_flat_area(posed)
                if area > best + 1e-9:
                    pose, best = transform, area
            if best < 0.02 * mesh.area:  # no usable flat top anywhere: the likeliest pose
                pose = transforms[0]
    posed = mesh.copy()
    posed.apply_transform(pose)
    return footprint_alignment(posed) @ pose


def footprint_alignment(mesh: trimesh.Trimesh) -> np.ndarray:
    """Yaw that makes the footprint's minimum-area bounding rectangle axis-aligned, long side x."""
    xy = mesh.convex_hull.vertices[:, :2]
    from scipy.spatial import ConvexHull

    hull = xy[ConvexHull(xy).vertices]
    best_area, best_angle = np.inf, 0.0
    for a, b in zip(hull, np.roll(hull, -1, axis=0)):
        angle = -np.arctan2(b[1] - a[1], b[0] - a[0])
        c, s = np.cos(angle), np.sin(angle)
        turned = xy @ np.array([[c, s], [-s, c]])
        area = np.prod(turned.max(0) - turned.min(0))
        if area < best_area - 1e-12:
            best_area, best_angle = area, angle
    c, s = np.cos(best_angle), np.sin(best_angle)
    turned = xy @ np.array([[c, s], [-s, c]])
    span = turned.max(0) - turned.min(0)
    if span[1] > span[0] + 1e-9:
        best_angle += np.pi / 2
    best_angle = float(np.round(best_angle, 9))
    return trimesh.transformations.rotation_matrix(best_angle, [0, 0, 1])


def cluster_decimate(mesh: trimesh.Trimesh, max_faces: int) -> trimesh.Trimesh:
    """Vertex clustering on a grid, coarsened until the mesh has at most ``max_faces``."""
    cell = mesh.extents.max() / 120
    out = mesh
    while len(out.faces) > max_faces:
        keys = np.floor((mesh.vertices - mesh.bounds[0]) / cell).astype(np.int64)
        _, cluster, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
        cluster = cluster.reshape(-1)
        verts = np.zeros((len(counts), 3))
        np.add.at(verts, cluster, mesh.vertices)
        verts /= counts[:, None]
        faces = cluster[mesh.faces]
        faces = faces[
            (faces[:, 0] != faces[:, 1])
            & (faces[:, 1] != faces[:, 2])
            & (faces[:, 0] != faces[:, 2])
        ]
        out = trimesh.Trimesh(verts, faces, process=True)
        out.update_faces(out.unique_faces())
        cell *= 1.25
    return out


# ---------------------------------------------------------------------------------------------
# coacd
# ---------------------------------------------------------------------------------------------
def coacd_key(mesh: trimesh.Trimesh, params: dict) -> str:
    digest = hashlib.sha256()
    digest.update(np.ascontiguousarray(mesh.vertices, dtype=np.float64).tobytes())
    digest.update(np.ascontiguousarray(mesh.faces, dtype=np.int64).tobytes())
    digest.update(json.dumps(params, sort_keys=True).encode())
    digest.update(metadata.version("coacd").encode())
    return digest.hexdigest()[:24]


def run_coacd(
    vertices: np.ndarray, faces: np.ndarray, params: dict
) -> list[tuple[np.ndarray, np.ndarray]]:
    import coacd

    coacd.set_log_level("error")
    parts = coacd.run_coacd(coacd.Mesh(vertices, faces), **params)
    return [(np.asarray(v, dtype=np.float64), np.asarray(f, dtype=np.int64)) for v, f in parts]


def decompose_all(bases: list[Base], args: Args) -> None:
    """Fill ``base.parts`` for every base, from the cache where possible, with a progress bar."""
    args.cache.mkdir(parents=True, exist_ok=True)
    todo = []
    for base in bases:
        key = coacd_key(base.geometry, base.coacd)
        cached = args.cache / f"{key}.npz"
        if cached.is_file() and not args.no_cache:
            with np.load(cached) as data:
                base.parts = [(data[f"v{i}"], data[f"f{i}"]) for i in range(int(data["n"]))]
        else:
            todo.append((base, cached))
    bar = tqdm(total=len(todo), desc="coacd", unit="mesh")

    def store(base, cached, parts):
        if not parts:
            raise RuntimeError(
                f"coacd returned no parts for {base.recipe.category} ({base.source})"
            )
        base.parts = parts
        arrays = {"n": np.array(len(parts))}
        for i, (v, f) in enumerate(parts):
            arrays[f"v{i}"], arrays[f"f{i}"] = v, f
        np.savez(cached, **arrays)
        bar.set_postfix_str(f"{base.recipe.category}: {len(parts)} parts")
        bar.update()

    if args.jobs > 1 and len(todo) > 1:
        import multiprocessing as mp

        with ProcessPoolExecutor(args.jobs, mp_context=mp.get_context("spawn")) as pool:
            futures = [
                (
                    base,
                    cached,
                    pool.submit(run_coacd, base.geometry.vertices, base.geometry.faces, base.coacd),
                )
                for base, cached in todo
            ]
            for base, cached, future in futures:
                store(base, cached, future.result())
    else:
        for base, cached in todo:
            bar.set_description(f"coacd {base.recipe.category}")
            store(base, cached, run_coacd(base.geometry.vertices, base.geometry.faces, base.coacd))
    bar.close()


# ---------------------------------------------------------------------------------------------
# Looks
# ---------------------------------------------------------------------------------------------
def rgba(rgb) -> list[float]:
    return [round(float(c), 4) for c in rgb] + [1.0]


def pattern_image(pattern: str, first, second, pixels: int = TEXTURE_PIXELS) -> Image.Image:
    """One period of a tileable pattern: a 2 x 2 checker, or two diagonal stripes."""
    i, j = np.meshgrid(np.arange(pixels), np.arange(pixels), indexing="ij")
    if pattern == "checker":
        mask = ((i * 2 // pixels) + (j * 2 // pixels)) % 2 == 0
    elif pattern == "stripes":
        mask = ((i + j) * 2 // pixels) % 2 == 0
    else:
        raise ValueError(f"unknown pattern {pattern!r}")
    image = np.where(mask[..., None], np.asarray(first), np.asarray(second))
    return Image.fromarray((image * 255).round().astype(np.uint8), "RGB")


def smooth(mesh: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray]:
    """Per-corner positions and normals (smooth below 30 degrees, sharp above)."""
    shaded = trimesh.graph.smooth_shade(mesh, angle=np.radians(30), facet_minarea=None)
    corners = shaded.faces.reshape(-1)
    return shaded.vertices[corners], shaded.vertex_normals[corners]


def solid_visual(mesh: trimesh.Trimesh, color) -> trimesh.Trimesh:
    shaded = trimesh.graph.smooth_shade(mesh, angle=np.radians(30), facet_minarea=None)
    out = trimesh.Trimesh(
        shaded.vertices, shaded.faces, vertex_normals=shaded.vertex_normals, process=False
    )
    out.visual = trimesh.visual.TextureVisuals(
        material=PBRMaterial(
            baseColorFactor=[int(round(255 * c)) for c in color[:3]] + [255],
            metallicFactor=0.0,
            roughnessFactor=0.6,
        )
    )
    return out


def patterned_visual(mesh: trimesh.Trimesh, image: Image.Image) -> trimesh.Trimesh:
    """Box-projected UVs (each face from its dominant axis) so the pattern has a fixed size."""
    positions, normals = smooth(mesh)
    tri = positions.reshape(-1, 3, 3)
    face_normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    axis = np.abs(face_normal).argmax(axis=1)
    keep = np.array([[1, 2], [0, 2], [0, 1]])[axis]  # the two other axes
    uv = (
        np.take_along_axis(tri, np.repeat(keep[:, None, :], 3, axis=1), axis=2).reshape(-1, 2)
        / TEXTURE_PERIOD
    )
    faces = np.arange(len(positions)).reshape(-1, 3)
    out = trimesh.Trimesh(positions, faces, vertex_normals=normals, process=False)
    out.visual = trimesh.visual.TextureVisuals(
        uv=uv, material=PBRMaterial(baseColorTexture=image, metallicFactor=0.0, roughnessFactor=0.6)
    )
    return out


def choose_look(split: str, rng: np.random.Generator, source_texture: bool) -> dict:
    if split == "train":
        if source_texture:
            return {"pattern": "source_texture", "colors": []}
        name = str(rng.choice(sorted(TRAIN_PALETTE)))
        return {"pattern": "solid", "colors": [name]}
    pattern = str(rng.choice(UNSEEN_PATTERNS))
    first, second = rng.choice(sorted(UNSEEN_PALETTE), size=2, replace=False)
    return {"pattern": pattern, "colors": [str(first), str(second)]}


def look_color(look: dict, split: str) -> list[float]:
    palette = TRAIN_PALETTE if split == "train" else UNSEEN_PALETTE
    if not look["colors"]:
        return [0.8, 0.8, 0.8, 1.0]
    return rgba(palette[look["colors"][0]])


# ---------------------------------------------------------------------------------------------
# Writing
# ---------------------------------------------------------------------------------------------
def glb_bytes(mesh: trimesh.Trimesh) -> bytes:
    return trimesh.exchange.gltf.export_glb(trimesh.Scene(mesh), include_normals=True)


def merged_hull(vertices: np.ndarray) -> trimesh.Trimesh:
    """A coacd part with its near-coplanar facets merged (qhull ``C-``, HULL_MERGE_DISTANCE).

    PhysX's cooking crashed on a part with points 8 um off a face plane.
    """
    from scipy.spatial import ConvexHull

    hull = ConvexHull(vertices, qhull_options=f"Qt C-{HULL_MERGE_DISTANCE}")
    return trimesh.convex.convex_hull(vertices[hull.vertices])


def simplified_hull(hull: trimesh.Trimesh, max_vertices: int) -> trimesh.Trimesh:
    """A part with at most ``max_vertices``: a farthest-point subset of its vertices, seeded with
    its extreme points and the points of its bottom face, so that its bounding box and a flat
    face it rests on are unchanged."""
    points = np.asarray(hull.vertices)
    if len(points) <= max_vertices:
        return hull
    bottom = np.flatnonzero(points[:, 2] < points[:, 2].min() + REST_FACE_BAND)
    chosen = sorted(
        {int(i) for i in np.concatenate([points.argmin(axis=0), points.argmax(axis=0), bottom])}
    )
    gap = np.min(np.linalg.norm(points[:, None] - points[chosen][None], axis=-1), axis=1)
    while len(chosen) < max_vertices:
        nxt = int(np.argmax(gap))
        chosen.append(nxt)
        gap = np.minimum(gap, np.linalg.norm(points - points[nxt], axis=1))
    return merged_hull(points[chosen])  # the subset can have near-coplanar facets again


def rest_rotation(
    hulls: list[trimesh.Trimesh], spin=(0.0, 0.0, 0.0), seconds: float = 1.5
) -> np.ndarray:
    """Where PhysX lets these convex parts come to rest on a floor, dropped from their pose
    with an angular velocity ``spin`` (rad/s)."""
    import sapien

    scene = sapien.Scene([sapien.physx.PhysxCpuSystem()])
    scene.set_timestep(0.01)
    material = sapien.physx.PhysxMaterial(0.8, 0.8, 0.0)
    floor = sapien.physx.PhysxRigidStaticComponent()
    floor.attach(sapien.physx.PhysxCollisionShapeBox(half_size=[1, 1, 0.05], material=material))
    ground = sapien.Entity()
    ground.add_component(floor)
    ground.set_pose(sapien.Pose([0, 0, -0.05]))
    scene.add_entity(ground)
    body = sapien.physx.PhysxRigidDynamicComponent()
    for hull in hulls:
        shape = sapien.physx.PhysxCollisionShapeConvexMesh(
            vertices=np.asarray(hull.vertices, np.float32),
            scale=np.ones(3, np.float32),
            material=material,
        )
        shape.set_density(500.0)
        body.attach(shape)
    entity = sapien.Entity()
    entity.add_component(body)
    bottom = min(float(h.bounds[0, 2]) for h in hulls)
    # dropped from above the task's 1 mm placement gap: a pose only balanced on a knife edge
    # (a bunny at 0.5 mm stays, at 1 mm tips 6.6 degrees) must be left, not kept
    entity.set_pose(sapien.Pose([0, 0, SETTLE_DROP - bottom]))
    scene.add_entity(entity)
    body.set_angular_velocity(np.asarray(spin, np.float32))
    for _ in range(int(seconds / 0.01)):
        scene.step()
    return entity.pose.to_transformation_matrix()[:3, :3]


def support_margin(points: np.ndarray, com: np.ndarray) -> float:
    """How far (m) the centre of mass projects inside the polygon the points rest on."""
    from scipy.spatial import ConvexHull, QhullError

    low = points[points[:, 2] < points[:, 2].min() + 1e-5, :2]
    try:
        polygon = ConvexHull(low)
    except (QhullError, ValueError):  # a point or an edge: no area to rest on
        return -np.inf
    return float(-np.max(polygon.equations @ np.array([com[0], com[1], 1.0])))


def settle(hulls: list[trimesh.Trimesh], geometry: trimesh.Trimesh) -> np.ndarray:
    """A rigid transform after which the decomposition rests in a stable pose (re-centred, aligned).

    The stable pose was chosen on the mesh (its hull, its centre of mass); the simulator sees
    the convex parts, whose centre of mass (PhysX: uniform density over the parts) differs by
    millimetres. If that centre projects less than SETTLE_MARGIN inside the face the object
    stands on (a bunny tipped 6 degrees, a duck 9, when dropped from 1 mm), take instead the
    nearest stable pose of the parts that clears the margin.
    """
    points = np.vstack([h.vertices for h in hulls])
    volumes = np.array([h.volume for h in hulls])
    com = volumes @ np.array([h.center_mass for h in hulls]) / volumes.sum()
    if support_margin(points, com) >= SETTLE_MARGIN:
        return np.eye(4)
    union = trimesh.convex.convex_hull(points)
    transforms, _ = trimesh.poses.compute_stable_poses(union, center_mass=com)
    best, best_key = None, None
    for transform in transforms:
        posed = trimesh.transform_points(points, transform)
        margin = support_margin(posed, trimesh.transform_points(com[None], transform)[0])
        tilt = float(np.arccos(np.clip(transform[2, 2], -1, 1)))
        key = (margin < SETTLE_MARGIN, tilt if margin >= SETTLE_MARGIN else -margin)
        if best_key is None or key < best_key:
            best, best_key = transform, key
    # turn the body's new down direction onto -z by the smallest rotation (no arbitrary yaw)
    down = best[:3, :3].T @ np.array([0, 0, -1.0])
    axis = np.cross(down, [0, 0, -1.0])
    angle = float(np.arctan2(np.linalg.norm(axis), np.dot(down, [0, 0, -1.0])))
    rest = trimesh.transformations.rotation_matrix(
        angle, axis if np.linalg.norm(axis) > 1e-12 else [1, 0, 0]
    )
    shape = geometry.copy()
    shape.apply_transform(rest)
    rest = footprint_alignment(shape) @ rest
    shape = geometry.copy()
    shape.apply_transform(rest)
    return trimesh.transformations.translation_matrix(centre(shape)) @ rest


def rest_tilt(hulls: list[trimesh.Trimesh]) -> float:
    """deg: the largest tilt PhysX leaves after drops with a nudge about each horizontal axis."""
    spins = [np.zeros(3)] + [
        SETTLE_SPIN * np.array(a, float) for a in ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0))
    ]
    return max(
        float(np.degrees(np.arccos(np.clip(rest_rotation(hulls, spin)[2, 2], -1, 1))))
        for spin in spins
    )


def rest_on_parts(visual: trimesh.Trimesh, hulls: list[trimesh.Trimesh]) -> None:
    """Make the visual's bottom the parts' bottom, then re-centre both on the visual's box.

    On a round bottom (a ball, a capsule) the simplified parts sit a few millimetres inside
    the smooth visual; the object rests on the parts, so the visual is flattened there (it
    would sink into the table) and the rest height is again half the visual's z extent.
    Parts a little below the visual (coacd remeshes open meshes) are fine: the pool places an
    object by its parts (``rest_height``) and the visual floats at most MAX_VISUAL_FLOAT.
    """
    floor = min(float(h.bounds[0, 2]) for h in hulls)
    if floor < visual.bounds[0, 2] - MAX_VISUAL_FLOAT:
        raise ValueError(
            f"collision parts reach {visual.bounds[0, 2] - floor:.4f} m below the visual"
        )
    vertices = visual.vertices.copy()
    vertices[:, 2] = np.maximum(vertices[:, 2], floor)
    visual.vertices = vertices
    shift = centre(visual)
    visual.apply_translation(shift)
    for hull in hulls:
        hull.apply_translation(shift)


def mass_range(volume: float, density: tuple[float, float]) -> list[float]:
    lo = float(np.clip(volume * density[0], MIN_MASS, MAX_OBJECT_MASS * 0.75))
    hi = float(np.clip(volume * density[1], lo * 1.5, MAX_OBJECT_MASS))
    return [round(lo, 4), round(hi, 4)]


def write_instances(base: Base, name_start: int, rng: np.random.Generator, out: Path) -> list[dict]:
    recipe = base.recipe
    folder = out / recipe.split / recipe.category
    folder.mkdir(parents=True, exist_ok=True)
    entries = []
    if recipe.density == DENSITY_HOLLOW:  # walls and cavity: the space the object takes up
        volume = base.geometry.convex_hull.volume
    elif base.geometry.is_watertight:
        volume = base.geometry.volume
    else:
        volume = sum(trimesh.Trimesh(v, f, process=False).convex_hull.volume for v, f in base.parts)
    for offset, scale in enumerate(base.scales):
        name = f"{recipe.category}_{name_start + offset}"
        geometry = base.geometry.copy()
        geometry.apply_scale(scale)
        hulls = [
            simplified_hull(merged_hull(vertices * scale), recipe.hull_vertices)
            for vertices, _ in base.parts
        ]
        rest = settle(hulls, geometry)  # on the parts the simulator will get
        geometry.apply_transform(rest)
        for hull in hulls:
            hull.apply_transform(rest)
        look = choose_look(recipe.split, rng, base.textured is not None)
        if base.textured is not None:
            visual = base.textured.copy()
            visual.apply_scale(scale)
            visual.apply_transform(rest)
        elif recipe.split == "train":
            shown = (
                geometry
                if len(geometry.faces) <= MAX_VISUAL_FACES
                else cluster_decimate(geometry, MAX_VISUAL_FACES)
            )
            visual = solid_visual(shown, look_color(look, "train"))
        else:
            first, second = (UNSEEN_PALETTE[c] for c in look["colors"])
            shown = (
                geometry
                if len(geometry.faces) <= MAX_VISUAL_FACES
                else cluster_decimate(geometry, MAX_VISUAL_FACES)
            )
            visual = patterned_visual(shown, pattern_image(look["pattern"], first, second))
        rest_on_parts(visual, hulls)
        visual_file = folder / f"{name}.glb"
        collision_file = folder / f"{name}.collision.ply"
        visual_file.write_bytes(glb_bytes(visual))
        # ASCII: SAPIEN's (assimp's) binary PLY reader crashed on one part out of ~800 whose
        # bytes it misread; obj and glb readers join touching parts' shared vertices.
        collision_file.write_bytes(
            trimesh.util.concatenate(hulls).export(file_type="ply", encoding="ascii")
        )
        tilt = rest_tilt(hulls)
        if tilt > 1.0:
            tqdm.write(f"warning: {name} tips {tilt:.1f} deg when dropped in PhysX")
        collision = trimesh.load(collision_file, force="mesh")
        bounds_gap = float(np.abs(collision.bounds - visual.bounds).max())
        entries.append(
            {
                "name": name,
                "category": recipe.category,
                "split": recipe.split,
                "visual": visual_file.relative_to(out).as_posix(),
                "collision": collision_file.relative_to(out).as_posix(),
                "visual_has_material": True,
                "color": look_color(look, recipe.split),
                "look": look,
                "size": [round(float(e), 5) for e in visual.extents],
                "mass_range": mass_range(volume * float(np.prod(scale)), recipe.density),
                "friction_range": [float(f) for f in recipe.friction],
                "scale": 1.0,
                "n_parts": len(base.parts),
                "visual_faces": len(visual.faces),
                "rest_height": round(-min(float(h.bounds[0, 2]) for h in hulls), 6),
                "collision_bounds_gap": round(bounds_gap, 5),
                "drop_tilt_deg": round(tilt, 2),
                "source": base.source,
                "license": base.license,
                "coacd": base.coacd,
            }
        )
    return entries


COOK_PROBE = """
import sys, numpy as np, sapien
material = sapien.physx.PhysxMaterial(0.8, 0.8, 0.0)
for path in sys.argv[1:]:
    print(path, flush=True)
    shapes = sapien.physx.PhysxCollisionShapeConvexMesh.load_multiple(path, np.ones(3, np.float32), material)
    print(len(shapes), flush=True)
"""


def check_cooking(paths: list[Path]) -> dict[str, int]:
    """Cook every collision file as the tasks will, in a child process (PhysX can crash on a
    degenerate part instead of raising); returns the shape count of each file."""
    import subprocess
    import sys

    result = subprocess.run(
        [sys.executable, "-c", COOK_PROBE, *map(str, paths)], capture_output=True, text=True
    )
    lines = result.stdout.split()
    counts = {lines[i]: int(lines[i + 1]) for i in range(0, len(lines) - 1, 2)}
    if result.returncode != 0:
        failed = lines[-1] if len(lines) % 2 else "?"
        raise RuntimeError(
            f"PhysX could not cook {failed} (exit {result.returncode}): {result.stderr[-400:]}"
        )
    return counts


def build(args: Args) -> dict:
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    manifest_path = out / "manifest.json"
    recipes = [r for r in RECIPES if not args.only or r.category in args.only]
    unknown = set(args.only) - {r.category for r in RECIPES}
    if unknown:
        raise SystemExit(f"unknown categories: {sorted(unknown)}")
    kept = []
    if args.only and manifest_path.is_file():
        kept = [
            e
            for e in json.loads(manifest_path.read_text())["objects"]
            if e["category"] not in args.only
        ]
    print(f"building {len(recipes)} categories into {out}")
    plans = []
    all_bases = []
    for recipe in tqdm(recipes, desc="meshes", unit="category"):
        rng = recipe_rng(args.seed, recipe.category)
        bases = bases_of(recipe, rng)
        plans.append((recipe, rng, bases))
        all_bases += bases
    decompose_all(all_bases, args)
    # Written to a staging folder first: a failure leaves the library as it was.
    stage = Path(tempfile.mkdtemp(prefix=".build-", dir=out))
    try:
        entries = []
        for _, rng, bases in tqdm(plans, desc="write", unit="category"):
            start = 0
            for base in bases:
                entries += write_instances(base, start, rng, stage)
                start += len(base.scales)
        cooked = check_cooking([stage / e["collision"] for e in entries])
        wrong = [e["name"] for e in entries if cooked[str(stage / e["collision"])] != e["n_parts"]]
        if wrong:
            raise RuntimeError(f"collision files that do not load as one shape per part: {wrong}")
        for recipe, _, _ in plans:  # a category is replaced whole: stale instances go
            folder = out / recipe.split / recipe.category
            if folder.is_dir():
                shutil.rmtree(folder)
            folder.parent.mkdir(parents=True, exist_ok=True)
            (stage / recipe.split / recipe.category).rename(folder)
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    entries += kept
    order = {r.category: i for i, r in enumerate(RECIPES)}
    entries.sort(
        key=lambda e: (order.get(e["category"], len(order)), int(e["name"].rsplit("_", 1)[1]))
    )
    manifest = {
        "format": 1,
        "generator": "python -m maniskill_hybrid.tools.build",
        "seed": args.seed,
        "versions": {pkg: metadata.version(pkg) for pkg in ("coacd", "trimesh", "pybullet")},
        "splits": {s: sorted({e["category"] for e in entries if e["split"] == s}) for s in SPLITS},
        "palettes": {
            "train": {k: list(v) for k, v in TRAIN_PALETTE.items()},
            "unseen": {k: list(v) for k, v in UNSEEN_PALETTE.items()},
        },
        "licenses": {"parametric": PARAMETRIC_LICENSE, "pybullet_data": PYBULLET_LICENSE},
        "objects": entries,
    }
    manifest_path.write_text(json.dumps(manifest, indent=1) + "\n")
    gaps = sorted(((e["collision_bounds_gap"], e["name"]) for e in entries), reverse=True)[:5]
    counts = {s: sum(e["split"] == s for e in entries) for s in SPLITS}
    print(f"wrote {len(entries)} objects {counts} to {manifest_path}")
    print("largest visual/collision bounds gaps (m):", ", ".join(f"{n} {g:.4f}" for g, n in gaps))
    return manifest


def main(args: Args) -> None:
    build(args)
    if args.sheet:
        from .sheet import render_contact_sheets

        for path in render_contact_sheets(args.out):
            print(f"contact sheet: {path}")


if __name__ == "__main__":
    main(tyro.cli(Args))

"""Parametric meshes for the object library, with trimesh and numpy only.

Every generator returns a watertight :class:`trimesh.Trimesh` in metres, z up, resting on
its bottom (the build re-centres it on its bounding box). Extrusions triangulate their
profile by ear clipping here, so neither shapely nor a triangulation package is needed.
"""

from __future__ import annotations

import numpy as np
import trimesh

# ---------------------------------------------------------------------------------------------
# Building blocks
# ---------------------------------------------------------------------------------------------


def _signed_area(poly: np.ndarray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _inside_triangle(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Whether points p [n, 2] lie inside (or on) the counter-clockwise triangle abc."""
    return (_edge(a, b, p) >= -1e-12) & (_edge(b, c, p) >= -1e-12) & (_edge(c, a, p) >= -1e-12)


def _edge(a: np.ndarray, b: np.ndarray, p: np.ndarray) -> np.ndarray:
    return (b[0] - a[0]) * (p[..., 1] - a[1]) - (b[1] - a[1]) * (p[..., 0] - a[0])


def triangulate(poly: np.ndarray) -> np.ndarray:
    """Ear-clipping triangulation of a simple polygon [n, 2]; returns [n - 2, 3] indices (CCW)."""
    poly = np.asarray(poly, dtype=np.float64)
    if _signed_area(poly) < 0:
        raise ValueError("triangulate expects a counter-clockwise polygon")
    remaining = list(range(len(poly)))
    triangles = []
    while len(remaining) > 3:
        n = len(remaining)
        for k in range(n):
            i, j, m = remaining[(k - 1) % n], remaining[k], remaining[(k + 1) % n]
            a, b, c = poly[i], poly[j], poly[m]
            if _edge(a, b, c) <= 1e-14:  # reflex or degenerate corner: not an ear
                continue
            others = [r for r in remaining if r not in (i, j, m)]
            if others and _inside_triangle(poly[others], a, b, c).any():
                continue
            triangles.append((i, j, m))
            remaining.pop(k)
            break
        else:
            raise ValueError("polygon is not simple: no ear found")
    triangles.append(tuple(remaining))
    return np.asarray(triangles, dtype=np.int64)


def extrude(poly: np.ndarray, height: float) -> trimesh.Trimesh:
    """Extrude a simple CCW polygon [n, 2] in the xy plane from z = 0 to z = ``height``."""
    poly = np.asarray(poly, dtype=np.float64)
    if _signed_area(poly) < 0:
        poly = poly[::-1]
    n = len(poly)
    tri = triangulate(poly)
    bottom = np.column_stack([poly, np.zeros(n)])
    top = np.column_stack([poly, np.full(n, height)])
    vertices = np.vstack([bottom, top])
    faces = [tri[:, ::-1], tri + n]  # bottom faces down, top faces up
    i = np.arange(n)
    j = (i + 1) % n
    faces.append(np.column_stack([i, j, j + n]))
    faces.append(np.column_stack([i, j + n, i + n]))
    mesh = trimesh.Trimesh(vertices, np.vstack(faces), process=True)
    _check_solid(mesh, "extrusion")
    return mesh


def extrude_side(profile_xz: np.ndarray, depth: float) -> trimesh.Trimesh:
    """Extrude a profile drawn in the xz plane along y, centred on y = 0."""
    mesh = extrude(profile_xz, depth)  # profile in xy, along z
    # (x, y, z) -> (x, z - depth/2 ... ) : map profile y to world z, extrusion z to world y.
    rotate = np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]], dtype=np.float64)
    mesh.apply_transform(rotate)
    mesh.apply_translation([0, depth / 2, 0])
    return mesh


def revolve(profile_rz: np.ndarray, sections: int = 48) -> trimesh.Trimesh:
    """Solid of revolution of an open profile [(r, z), ...] that starts and ends on the axis.

    The profile runs from the bottom centre (r = 0) outwards and up to the top centre
    (r = 0), counter-clockwise in the rz half plane so that normals face outwards.
    """
    profile = np.asarray(profile_rz, dtype=np.float64)
    if profile[0, 0] != 0 or profile[-1, 0] != 0:
        raise ValueError("a revolved profile must start and end on the axis (r = 0)")
    mesh = trimesh.creation.revolve(profile, sections=sections)
    mesh.merge_vertices()
    mesh.update_faces(mesh.nondegenerate_faces())
    mesh.remove_unreferenced_vertices()
    if mesh.volume < 0:
        mesh.invert()
    _check_solid(mesh, "revolution")
    return mesh


def convex(points: np.ndarray) -> trimesh.Trimesh:
    """The convex hull of a point set."""
    return trimesh.convex.convex_hull(np.asarray(points, dtype=np.float64))


def circle(radius: float, count: int, start: float = 0.0) -> np.ndarray:
    angles = start + np.linspace(0, 2 * np.pi, count, endpoint=False)
    return radius * np.column_stack([np.cos(angles), np.sin(angles)])


def _check_solid(mesh: trimesh.Trimesh, what: str) -> None:
    if not mesh.is_watertight or mesh.volume <= 0:
        raise ValueError(f"{what}: generated mesh is not a closed solid")


# ---------------------------------------------------------------------------------------------
# Shapes (all sizes in metres)
# ---------------------------------------------------------------------------------------------


def box(x: float, y: float, z: float) -> trimesh.Trimesh:
    return trimesh.creation.box(extents=[x, y, z])


def cylinder(radius: float, height: float, sections: int = 40) -> trimesh.Trimesh:
    return trimesh.creation.cylinder(radius=radius, height=height, sections=sections)


def capsule_lying(radius: float, length: float) -> trimesh.Trimesh:
    """A capsule lying along x; ``length`` is its total length."""
    sections = 16
    mesh = trimesh.creation.capsule(
        height=length - 2 * radius, radius=radius, count=[sections, sections]
    )
    mesh.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
    # half a section about the axis: it rests on a flat facet, not on a ridge it would roll off
    mesh.apply_transform(trimesh.transformations.rotation_matrix(np.pi / sections, [1, 0, 0]))
    return mesh


def frustum(
    bottom_radius: float, top_radius: float, height: float, sections: int = 40
) -> trimesh.Trimesh:
    ring = circle(1.0, sections)
    return convex(
        np.vstack(
            [
                np.column_stack([bottom_radius * ring, np.zeros(sections)]),
                np.column_stack([top_radius * ring, np.full(sections, height)]),
            ]
        )
    )


def prism(sides: int, radius: float, height: float, start: float = 0.0) -> trimesh.Trimesh:
    """A right prism on a regular polygon, the polygon face up."""
    return extrude(circle(radius, sides, start), height)


def wedge(length: float, width: float, low: float, high: float) -> trimesh.Trimesh:
    """A ramp along x: height ``low`` at one end and ``high`` at the other."""
    return extrude_side(np.array([[0, 0], [length, 0], [length, low], [0, high]]), width)


def pyramid_frustum(bottom: float, top: float, height: float) -> trimesh.Trimesh:
    b, t = bottom / 2, top / 2
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=np.float64)
    return convex(
        np.vstack(
            [
                np.column_stack([b * corners, np.zeros(4)]),
                np.column_stack([t * corners, np.full(4, height)]),
            ]
        )
    )


def dome(radius: float, height: float, sections: int = 40) -> trimesh.Trimesh:
    """A spherical cap of base ``radius`` and ``height``, flat side down."""
    sphere_r = (radius**2 + height**2) / (2 * height)
    angles = np.linspace(np.arcsin(radius / sphere_r), 0, 12)
    profile = [(0.0, 0.0)] + [
        (sphere_r * np.sin(a), height - sphere_r + sphere_r * np.cos(a)) for a in angles
    ]
    profile[-1] = (0.0, height)
    return revolve(np.asarray(profile), sections)


def l_plate(a: float, b: float, t: float, height: float) -> trimesh.Trimesh:
    """An L-shaped plate lying flat: arms ``a`` (x) and ``b`` (y), arm width ``t``."""
    return extrude(np.array([[0, 0], [a, 0], [a, t], [t, t], [t, b], [0, b]]), height)


def t_plate(bar: float, stem: float, t: float, height: float) -> trimesh.Trimesh:
    """A T-shaped plate lying flat: a bar of length ``bar`` and a stem of length ``stem``."""
    h = bar / 2
    s = t / 2
    return extrude(
        np.array(
            [
                [-s, 0],
                [s, 0],
                [s, stem],
                [h, stem],
                [h, stem + t],
                [-h, stem + t],
                [-h, stem],
                [-s, stem],
            ]
        ),
        height,
    )


def u_plate(width: float, depth: float, t: float, height: float) -> trimesh.Trimesh:
    """A U-shaped plate lying flat, open towards +y."""
    w = width / 2
    return extrude(
        np.array(
            [
                [-w, 0],
                [w, 0],
                [w, depth],
                [w - t, depth],
                [w - t, t],
                [-w + t, t],
                [-w + t, depth],
                [-w, depth],
            ]
        ),
        height,
    )


def cross_plate(span: float, t: float, height: float) -> trimesh.Trimesh:
    """A plus-shaped plate lying flat."""
    a, s = span / 2, t / 2
    return extrude(
        np.array(
            [
                [s, -a],
                [s, -s],
                [a, -s],
                [a, s],
                [s, s],
                [s, a],
                [-s, a],
                [-s, s],
                [-a, s],
                [-a, -s],
                [-s, -s],
                [-s, -a],
            ]
        ),
        height,
    )


def stairs(steps: int, run: float, rise: float, width: float) -> trimesh.Trimesh:
    """A staircase block along x, ``steps`` steps of ``run`` by ``rise``."""
    profile = [(0.0, 0.0), (steps * run, 0.0)]
    for k in range(steps, 0, -1):
        profile += [(k * run, (steps - k + 1) * rise), ((k - 1) * run, (steps - k + 1) * rise)]
    profile = np.asarray(profile)
    return extrude_side(profile, width)


def bottle(
    radius: float, height: float, neck_radius: float, neck_height: float, sections: int = 40
) -> trimesh.Trimesh:
    """An upright bottle: a body with rounded shoulders and a neck with a flat cap."""
    body = height - neck_height
    shoulder = min(radius - neck_radius, 0.35 * body)
    profile = [(0.0, 0.0), (radius * 0.92, 0.0), (radius, radius * 0.08), (radius, body - shoulder)]
    for a in np.linspace(0, np.pi / 2, 7)[1:]:
        profile.append(
            (
                neck_radius + (radius - neck_radius) * np.cos(a),
                body - shoulder + shoulder * np.sin(a),
            )
        )
    profile += [
        (neck_radius, height - 0.004),
        (neck_radius * 1.08, height - 0.002),
        (neck_radius * 1.08, height),
        (0.0, height),
    ]
    return revolve(np.asarray(profile), sections)


def inverted_bowl(
    radius: float, height: float, wall: float, foot_radius: float, sections: int = 40
) -> trimesh.Trimesh:
    """A bowl turned upside down (its flat foot on top, for the suction cup), hollow below."""
    inner_r, inner_h = radius - wall, height - wall
    inner = [(inner_r * np.cos(a), inner_h * np.sin(a)) for a in np.linspace(np.pi / 2, 0, 10)]
    outer = [(radius * np.cos(a), height * np.sin(a)) for a in np.linspace(0, np.pi / 2, 12)]
    outer = [(r, z) for r, z in outer if r > foot_radius + 1e-4]
    # inner apex -> down the inside -> rim -> up the outside -> foot ring -> top centre
    profile = [(0.0, inner_h)] + inner[1:] + outer + [(foot_radius, height), (0.0, height)]
    return revolve(np.asarray(profile), sections)


def spool(
    flange_radius: float, core_radius: float, height: float, flange: float, sections: int = 40
) -> trimesh.Trimesh:
    """A thread spool standing upright: two flanges joined by a narrower core."""
    f, c = flange_radius, core_radius
    profile = [
        (0, 0),
        (f, 0),
        (f, flange),
        (c, flange),
        (c, height - flange),
        (f, height - flange),
        (f, height),
        (0, height),
    ]
    return revolve(np.asarray(profile, dtype=np.float64), sections)


def star_plate(points: int, outer: float, inner: float, height: float) -> trimesh.Trimesh:
    angles = np.pi / 2 + np.arange(2 * points) * np.pi / points
    radii = np.where(np.arange(2 * points) % 2 == 0, outer, inner)
    return extrude(np.column_stack([radii * np.cos(angles), radii * np.sin(angles)]), height)


def gear_plate(teeth: int, root: float, tip: float, height: float) -> trimesh.Trimesh:
    """A spur-gear-like plate: trapezoid teeth on a disc."""
    pts = []
    step = 2 * np.pi / teeth
    for k in range(teeth):
        a = k * step
        for da, r in ((0.0, root), (0.2 * step, tip), (0.5 * step, tip), (0.7 * step, root)):
            pts.append((r * np.cos(a + da), r * np.sin(a + da)))
    return extrude(np.asarray(pts), height)


def crescent_plate(
    radius: float, cut_radius: float, offset: float, height: float, count: int = 40
) -> trimesh.Trimesh:
    """A disc of ``radius`` minus a disc of ``cut_radius`` centred ``offset`` along +x."""
    # Intersection of the circles x^2 + y^2 = R^2 and (x - d)^2 + y^2 = r^2.
    R, r, d = radius, cut_radius, offset
    x = (R**2 - r**2 + d**2) / (2 * d)
    y = np.sqrt(R**2 - x**2)
    outer_a = np.arctan2(y, x)
    inner_a = np.arctan2(y, x - d)
    outer = [
        (R * np.cos(a), R * np.sin(a)) for a in np.linspace(outer_a, 2 * np.pi - outer_a, count)
    ]
    # back along the cut circle through its far side (angle pi), which lies inside the disc
    inner = [
        (d + r * np.cos(a), r * np.sin(a))
        for a in np.linspace(2 * np.pi - inner_a, inner_a, count)[1:-1]
    ]
    return extrude(np.asarray(outer + inner), height)


def arch(
    width: float, height: float, depth: float, opening: float, count: int = 16
) -> trimesh.Trimesh:
    """A bridge-like block along x standing on two legs, a round opening under a flat top."""
    w, r = width / 2, opening / 2
    arc = [(r * np.cos(a), r * np.sin(a)) for a in np.linspace(0, np.pi, count)]
    profile = (
        [(-w, 0.0), (-r, 0.0)] + arc[::-1][1:-1] + [(r, 0.0), (w, 0.0), (w, height), (-w, height)]
    )
    return extrude_side(np.asarray(profile), depth)

"""The build reproduces the committed files; the parametric shapes are closed solids."""

from __future__ import annotations

import json

import numpy as np
import pytest

from maniskill_hybrid.objects.catalog import ASSET_ROOT, MANIFEST
from maniskill_hybrid.tools import shapes


def test_seeded_build_reproduces_the_committed_files(tmp_path):
    """A parametric shape, a pybullet_data mesh and a concave one, rebuilt from scratch."""
    pytest.importorskip("coacd")
    pytest.importorskip("pybullet_data")
    from maniskill_hybrid.tools.build import Args, build

    out = tmp_path / "library"
    build(Args(out=out, only=("box", "jenga", "u_channel"), cache=tmp_path / "cache", sheet=False))
    rebuilt = json.loads((out / "manifest.json").read_text())["objects"]
    committed = {e["name"]: e for e in json.loads(MANIFEST.read_text())["objects"]}
    assert {e["category"] for e in rebuilt} == {"box", "jenga", "u_channel"}
    for entry in rebuilt:
        assert entry == committed[entry["name"]]
        for key in ("visual", "collision"):
            assert (out / entry[key]).read_bytes() == (ASSET_ROOT / entry[key]).read_bytes(), entry[
                key
            ]


def test_ear_clipping_keeps_the_area_of_a_concave_polygon():
    star = np.array(
        [
            [np.cos(a) * r, np.sin(a) * r]
            for a, r in zip(np.linspace(0, 2 * np.pi, 10, endpoint=False), [1, 0.4] * 5)
        ]
    )
    triangles = shapes.triangulate(star)
    assert len(triangles) == len(star) - 2
    a, b, c = (star[triangles[:, i]] for i in range(3))
    areas = 0.5 * (
        (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    )
    assert (areas > 0).all()
    assert np.isclose(areas.sum(), shapes._signed_area(star))


@pytest.mark.parametrize(
    "mesh",
    [
        shapes.l_plate(0.08, 0.06, 0.025, 0.02),
        shapes.stairs(3, 0.025, 0.02, 0.05),
        shapes.arch(0.1, 0.05, 0.04, 0.05),
        shapes.crescent_plate(0.05, 0.042, 0.035, 0.025),
        shapes.gear_plate(10, 0.035, 0.045, 0.025),
        shapes.inverted_bowl(0.06, 0.045, 0.005, 0.025),
        shapes.bottle(0.03, 0.12, 0.012, 0.03),
        shapes.spool(0.035, 0.018, 0.06, 0.012),
        shapes.capsule_lying(0.02, 0.09),
    ],
)
def test_parametric_shapes_are_closed_solids(mesh):
    assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0

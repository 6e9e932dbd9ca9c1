"""The committed library: counts, disjoint splits, files, sizes, ranges, looks, licences."""

from __future__ import annotations

import os
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import trimesh

from maniskill_hybrid.objects.catalog import ASSET_ROOT, MAX_OBJECT_MASS, MAX_SIZE, MIN_SIZE, SPLITS
from maniskill_hybrid.tools.recipes import TRAIN_PALETTE, UNSEEN_PALETTE, UNSEEN_PATTERNS

REPO = Path(__file__).resolve().parents[2]


def by_split(manifest, split):
    return [e for e in manifest["objects"] if e["split"] == split]


def test_category_counts_and_disjoint_splits(manifest):
    train = {e["category"] for e in by_split(manifest, "train")}
    unseen = {e["category"] for e in by_split(manifest, "unseen")}
    assert len(train) >= 24, sorted(train)
    assert len(unseen) >= 8, sorted(unseen)
    assert not train & unseen
    assert manifest["splits"] == {"train": sorted(train), "unseen": sorted(unseen)}
    per_category = Counter(e["category"] for e in manifest["objects"])
    assert min(per_category.values()) >= 3, per_category  # several instances of every category
    names = [e["name"] for e in manifest["objects"]]
    assert len(names) == len(set(names))


def test_files_exist_and_stay_small(manifest):
    for entry in manifest["objects"]:
        for key in ("visual", "collision"):
            assert (ASSET_ROOT / entry[key]).is_file(), entry[key]
            assert entry[key].startswith(f"{entry['split']}/{entry['category']}/"), entry[key]
    total = sum(f.stat().st_size for f in ASSET_ROOT.rglob("*") if f.is_file())
    assert total < 30e6, f"object library is {total / 1e6:.1f} MB"
    referenced = {entry[k] for entry in manifest["objects"] for k in ("visual", "collision")}
    on_disk = {
        p.relative_to(ASSET_ROOT).as_posix()
        for s in SPLITS
        for p in (ASSET_ROOT / s).rglob("*")
        if p.is_file()
    }
    assert on_disk == referenced, "stray or missing files under train/ or unseen/"
    for split in SPLITS:
        assert (ASSET_ROOT / f"{split}.png").is_file(), "contact sheet missing"


def test_sizes_masses_frictions_in_range(manifest):
    for e in manifest["objects"]:
        size = np.asarray(e["size"])
        assert MIN_SIZE <= size.max() <= MAX_SIZE, (e["name"], size)
        assert size.min() >= 0.008, (e["name"], size)
        lo, hi = e["mass_range"]
        assert 0 < lo < hi <= MAX_OBJECT_MASS, (e["name"], e["mass_range"])
        flo, fhi = e["friction_range"]
        assert 0.3 <= flo < fhi <= 1.2, (e["name"], e["friction_range"])
        assert e["source"] and e["license"], e["name"]
        assert e["n_parts"] >= 1


def test_sources_and_licences(manifest):
    for e in manifest["objects"]:
        if e["source"].startswith("pybullet_data"):
            assert e["license"].startswith("zlib"), e["name"]
        else:
            assert e["source"].startswith("trimesh parametric") and e["license"].startswith(
                "MIT"
            ), e["name"]
    assert any(e["source"].startswith("pybullet_data") for e in manifest["objects"])


def test_meshes_are_canonical_and_match_the_manifest(specs):
    """Origin at the bounding-box centre, the manifest's size, collision where the visual is."""
    for spec in specs:
        visual = spec.mesh()
        assert np.abs(visual.bounds.mean(axis=0)).max() < 1e-4, spec.name
        assert np.allclose(visual.extents, spec.size, atol=1e-4), spec.name
        parts = trimesh.load(spec.collision_path, force="mesh", process=False)
        # one connected component per convex part: what SAPIEN turns into one shape each
        assert parts.body_count == spec.n_parts, spec.name
        # a few mm at most (coacd remeshes open meshes); the bottom decides the rest height
        assert np.abs(parts.bounds - visual.bounds).max() < 0.004, spec.name
        assert abs(parts.bounds[0, 2] - visual.bounds[0, 2]) < 0.002, spec.name


def test_concave_objects_have_several_parts(specs):
    for category in ("mug", "torus", "bowl", "u_channel", "spool"):
        parts = [s.n_parts for s in specs if s.category == category]
        assert parts and min(parts) > 1, (category, parts)


def test_splits_look_different(manifest):
    """Train: plain train-palette colours (and two source textures); unseen: patterns only."""
    for e in by_split(manifest, "train"):
        assert e["look"]["pattern"] in ("solid", "source_texture"), e["name"]
        assert set(e["look"]["colors"]) <= set(TRAIN_PALETTE), e["name"]
    for e in by_split(manifest, "unseen"):
        assert e["look"]["pattern"] in UNSEEN_PATTERNS, e["name"]
        assert set(e["look"]["colors"]) <= set(UNSEEN_PALETTE), e["name"]
    train_rgb = np.array(list(TRAIN_PALETTE.values()))
    for rgb in UNSEEN_PALETTE.values():
        assert np.linalg.norm(train_rgb - rgb, axis=1).min() > 0.2, rgb
    sources = {
        e["category"]
        for e in by_split(manifest, "train")
        if e["look"]["pattern"] == "source_texture"
    }
    assert sources <= {"duck", "domino"}


def test_repo_root_assets_link():
    link = REPO / "assets"
    assert link.is_symlink() and os.readlink(link) == "maniskill_hybrid/assets"
    assert (link / "objects" / "manifest.json").resolve() == (
        ASSET_ROOT / "manifest.json"
    ).resolve()


@pytest.mark.parametrize("split", SPLITS)
def test_contact_sheet_has_a_tile_per_category(manifest, split):
    from PIL import Image

    from maniskill_hybrid.tools.sheet import COLUMNS, LABEL, TILE

    count = len(manifest["splits"][split])
    with Image.open(ASSET_ROOT / f"{split}.png") as image:
        columns = min(COLUMNS, count)
        rows = -(-count // columns)
        assert image.size == (columns * TILE[0], LABEL + rows * (TILE[1] + LABEL))

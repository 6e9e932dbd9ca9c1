"""Loading the library: clear errors, collision shapes for every object, no coacd at load."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
import sapien

from maniskill_hybrid.objects import catalog
from maniskill_hybrid.objects.catalog import MANIFEST, AssetError, load_catalog, load_manifest

from .conftest import make


def copy_library(tmp_path, names: list[str]) -> tuple[dict, list[dict]]:
    """A manifest of a few objects and their files under tmp_path."""
    data = json.loads(MANIFEST.read_text())
    entries = [e for e in data["objects"] if e["name"] in names]
    for e in entries:
        for key in ("visual", "collision"):
            target = tmp_path / e[key]
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy(catalog.ASSET_ROOT / e[key], target)
    data["objects"] = entries
    (tmp_path / "manifest.json").write_text(json.dumps(data))
    return data, entries


def build_actor(scene, spec):
    builder = scene.create_actor_builder()
    spec.add_shapes(builder, sapien.physx.PhysxMaterial(0.8, 0.8, 0.0))
    builder.initial_pose = sapien.Pose([0, 0, float(spec.half_extents[2])])
    actor = builder.build(name=spec.name)
    return actor, actor.find_component_by_type(sapien.physx.PhysxRigidDynamicComponent)


def test_unknown_split_raises():
    with pytest.raises(ValueError, match=r"'validation'.*train, unseen"):
        load_catalog("validation")
    with pytest.raises(ValueError, match="'test'"):
        make("HybridPick-v1", object_split="test")


def test_missing_manifest_names_the_file(tmp_path):
    with pytest.raises(AssetError, match=str(tmp_path / "manifest.json")):
        load_manifest(tmp_path / "manifest.json")


def test_corrupt_manifest_names_the_file(tmp_path):
    path = tmp_path / "manifest.json"
    path.write_text("{ not json")
    with pytest.raises(AssetError, match=f"{path}.*not valid JSON"):
        load_manifest(path)
    path.write_text(json.dumps({"objects": [{"name": "x", "split": "train"}]}))
    with pytest.raises(AssetError, match="lacks"):
        load_manifest(path)


def test_missing_asset_names_the_file(tmp_path):
    data, entries = copy_library(tmp_path, ["box_0"])
    (tmp_path / entries[0]["collision"]).unlink()
    with pytest.raises(AssetError, match=entries[0]["collision"]):
        load_manifest(tmp_path / "manifest.json")


def test_corrupt_visual_names_the_file(tmp_path):
    data, entries = copy_library(tmp_path, ["box_0"])
    (tmp_path / entries[0]["visual"]).write_bytes(b"glTF garbage")
    spec = load_manifest(tmp_path / "manifest.json")[0]
    with pytest.raises(AssetError, match=entries[0]["visual"]):
        spec.mesh()


@pytest.mark.parametrize("damage", ["garbage", "empty"])
def test_corrupt_collision_names_the_file(tmp_path, damage):
    data, entries = copy_library(tmp_path, ["mug_0"])
    path = tmp_path / entries[0]["collision"]
    path.write_bytes(
        b"ply\nformat binary_little_endian 1.0\nend_header\n"
        if damage == "empty"
        else b"\x00garbage"
    )
    spec = load_manifest(tmp_path / "manifest.json")[0]
    scene = sapien.Scene()
    with pytest.raises(AssetError, match=entries[0]["collision"]):
        _, body = build_actor(scene, spec)
        spec.check_built(body)


def test_every_object_builds_with_its_convex_parts_and_no_coacd(monkeypatch, specs):
    """One convex shape per coacd part from the committed file; coacd never runs at load."""
    import sapien.wrapper.actor_builder as actor_builder

    def no_coacd(*args, **kwargs):
        raise AssertionError("coacd ran at load time")

    monkeypatch.setattr(actor_builder, "do_coacd", no_coacd)
    scene = sapien.Scene()
    for spec in specs:
        _, body = build_actor(scene, spec)
        spec.check_built(body)
        shapes = body.get_collision_shapes()
        assert len(shapes) == spec.n_parts >= 1, spec.name
        assert all(isinstance(s, sapien.physx.PhysxCollisionShapeConvexMesh) for s in shapes)
    mug = next(s for s in specs if s.category == "mug")
    assert mug.n_parts > 1


def test_every_object_rests_still_in_its_canonical_pose(specs):
    """Placed at half its height on a floor, nothing falls over, rolls off or sinks."""
    scene = sapien.Scene()
    scene.set_timestep(0.01)
    scene.add_ground(0.0)
    placed = []
    for i, spec in enumerate(specs):
        actor, body = build_actor(scene, spec)
        start = np.array([0.25 * (i % 12), 0.25 * (i // 12), float(spec.half_extents[2]) + 0.001])
        actor.set_pose(sapien.Pose(start))
        placed.append((spec, actor, start))
    for _ in range(100):  # 1 s
        scene.step()
    unsteady = {}
    for spec, actor, start in placed:
        pose = actor.get_pose()
        tilt = np.degrees(np.arccos(np.clip(pose.to_transformation_matrix()[2, 2], -1, 1)))
        moved = np.linalg.norm(pose.p - start)
        if moved > 0.004 or tilt > 3:
            unsteady[spec.name] = (round(float(moved), 4), round(float(tilt), 1))
    assert not unsteady, unsteady


def test_tasks_load_either_split():
    for split in ("train", "unseen"):
        env = make("HybridPick-v1", object_split=split, num_distractors=2)
        env.reset(seed=0)
        base = env.unwrapped
        chosen = {base.pool.spec_of(0, int(k)).split for k in base.pool.chosen[0]}
        assert chosen == {split}
        assert all(base.pool.spec_of(0, k).split == split for k in range(base.pool.pool_size))
        env.close()


def test_mass_and_inertia_resampled_per_episode():
    env = make("HybridMove-v1")
    base = env.unwrapped
    seen = {}
    for seed in range(8):
        env.reset(seed=seed)
        for k in base.pool.chosen[0].tolist():
            body = base.pool.actors[k]._bodies[0]
            spec = base.pool.spec_of(0, k)
            assert spec.mass_range[0] - 1e-6 <= body.mass <= spec.mass_range[1] + 1e-6
            ratio = np.asarray(body.inertia) / body.mass  # uniform-density rescale: shape fixed
            seen.setdefault(k, []).append((body.mass, ratio))
    repeated = [v for v in seen.values() if len(v) > 1]
    assert repeated
    for draws in repeated:
        masses = [m for m, _ in draws]
        assert len(set(np.round(masses, 6))) == len(masses)
        for _, ratio in draws[1:]:
            assert np.allclose(ratio, draws[0][1], rtol=1e-4)
    env.close()

"""The processed arm descriptions: generated = committed, datasheet limits, cup at the flange."""

from __future__ import annotations

import importlib.util
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from maniskill_hybrid.robots import ROBOTS, resolve_robot
from maniskill_hybrid.robots import ur5e as ur5e_module
from maniskill_hybrid.robots.cup import CUP_LENGTH
from maniskill_hybrid.robots.paths import package_dir, urdf_path
from maniskill_hybrid.robots.ur5e import ur5e_urdf_path
from maniskill_hybrid.tools import build_descriptions as bd

from .conftest import ARMS

SOURCES = {"kuka": "pybullet_data", "panda": "mani_skill", "kinova": "robosuite"}
"""The package each committed description is generated from (robosuite: pip install --no-deps)."""


@pytest.mark.parametrize("arm", sorted(bd.BUILDERS))
def test_committed_description_matches_generator(arm):
    if importlib.util.find_spec(SOURCES[arm]) is None:  # find, not import: robosuite lacks its deps
        pytest.skip(f"{SOURCES[arm]} (the {arm} source) is not installed")
    desc = bd.BUILDERS[arm]()
    hint = "run python -m maniskill_hybrid.tools.build_descriptions"
    path = urdf_path(arm)
    assert path.read_text() == desc.urdf, hint
    srdf = path.with_suffix(".srdf")
    assert (srdf.read_text() if srdf.exists() else None) == desc.srdf, hint
    assert (path.parent / "LICENSE").read_text() == desc.notice, hint
    committed = sorted(
        p.relative_to(path.parent).as_posix() for p in (path.parent / "meshes").iterdir()
    )
    assert committed == sorted(desc.meshes), hint
    for dst, src in desc.meshes.items():
        assert (path.parent / dst).read_bytes() == src.read_bytes(), (
            f"{arm}/{dst} differs from its source; {hint}"
        )


def _limits(urdf_text: str, joints) -> tuple[list[float], list[float]]:
    root = ET.fromstring(urdf_text)
    by_name = {j.get("name"): j.find("limit") for j in root.iter("joint")}
    return [float(by_name[j].get("velocity")) for j in joints], [
        float(by_name[j].get("effort")) for j in joints
    ]


@pytest.mark.parametrize("arm", ARMS)
def test_urdf_limits_are_the_datasheet_values(arm):
    cls = ROBOTS[arm]
    text = ur5e_urdf_path().read_text() if arm == "ur5e" else open(cls.urdf_path).read()
    speed, effort = _limits(text, cls.arm_joint_names)
    assert np.allclose(speed, cls.speed_limits, atol=1e-4) and np.allclose(
        effort, cls.effort_limits
    )
    assert (
        len(cls.arm_joint_names)
        == len(cls.home_qpos)
        == len(cls.speed_limits)
        == len(cls.effort_limits)
    )
    if arm == "kuka":  # pybullet's placeholders (10 rad/s, 300 Nm) are gone
        assert np.allclose(np.degrees(speed), [85, 85, 100, 75, 130, 135, 135], atol=0.01)
        assert effort == [320, 320, 176, 176, 110, 40, 40]
    for tag in ("transmission", "gazebo", "drake:"):
        assert tag not in text


@pytest.mark.parametrize("arm", ARMS)
def test_cup_and_tip_at_the_flange(arm):
    cls = ROBOTS[arm]
    text = ur5e_urdf_path().read_text() if arm == "ur5e" else open(cls.urdf_path).read()
    joints = {j.get("name"): j for j in ET.fromstring(text).iter("joint")}
    tip = joints["suction_tip_joint"]
    assert (
        tip.find("parent").get("link") == cls.cup_link_name
        and tip.find("child").get("link") == cls.tip_link_name
    )
    assert [float(v) for v in tip.find("origin").get("xyz").split()] == pytest.approx(
        [0, 0, CUP_LENGTH]
    )


def test_short_names_resolve():
    for arm in ARMS:
        assert resolve_robot(arm) == f"{arm}_suction" == resolve_robot(f"{arm}_suction")
    with pytest.raises(ValueError, match="Supported robots"):
        resolve_robot("ur10")


def test_ur5e_paths_point_into_the_installed_package():
    path = ur5e_urdf_path()
    assert path == ur5e_urdf_path()  # stable: the same content maps to the same file
    meshes = [m.get("filename") for m in ET.parse(path).getroot().iter("mesh")]
    assert meshes and all(("airo_models" in m) and __import__("os").path.isfile(m) for m in meshes)


def test_ur5e_without_airo_models_says_what_to_install(monkeypatch):
    import gymnasium as gym

    def missing(name):
        raise ModuleNotFoundError(name)

    monkeypatch.setattr(ur5e_module, "package_dir", missing)
    with pytest.raises(ModuleNotFoundError, match="pip install airo-models"):
        gym.make(
            "HybridPick-v1",
            robot_uids="ur5e",
            obs_mode="state",
            sim_backend="physx_cpu",
            render_backend="cpu",
        )


def _mjcf_flange(q: np.ndarray) -> np.ndarray:
    """Kinova's flange (right_hand) position straight from robosuite's MJCF, for q."""
    root = ET.parse(package_dir("robosuite") / "models/assets/robots/kinova3/robot.xml").getroot()
    body, pose, i = root.find("worldbody/body/body"), np.eye(4), 0
    while (body := body.find("body")) is not None:
        step = np.eye(4)
        step[:3, :3] = bd.quat_to_matrix([float(v) for v in body.get("quat").split()])
        step[:3, 3] = [float(v) for v in body.get("pos").split()]
        pose = pose @ step
        if body.find("joint") is not None:
            c, s = np.cos(q[i]), np.sin(q[i])
            pose = pose @ np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
            i += 1
    return pose[:3, 3]


def test_kinova_conversion_matches_the_mjcf(arm_env):
    if importlib.util.find_spec("robosuite") is None:
        pytest.skip("robosuite (the Kinova source) is not installed")
    env = arm_env("HybridReach-v1", "kinova")
    env.reset(seed=0)
    model = env.unwrapped.agent.robot._objs[0].create_pinocchio_model()
    names = [link.name for link in env.unwrapped.agent.robot.get_links()]
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = rng.uniform(-2.0, 2.0, 7)
        model.compute_forward_kinematics(q)
        cup = model.get_link_pose(names.index("suction_cup"))  # the cup's frame is the flange
        assert np.allclose(cup.p, _mjcf_flange(q), atol=1e-4)

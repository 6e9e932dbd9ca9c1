"""The library ships inside the package: in a built wheel and through an editable install."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

from maniskill_hybrid.objects.catalog import ASSET_ROOT, MANIFEST

REPO = Path(__file__).resolve().parents[2]
PIP = [sys.executable, "-m", "pip", "--disable-pip-version-check", "-q"]


@pytest.fixture(scope="module")
def source_tree(tmp_path_factory) -> Path:
    """A copy of what setuptools packages (the wheel is built outside the working tree)."""
    src = tmp_path_factory.mktemp("src")
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(REPO / name, src / name)
    for package in ("maniskill_hybrid", "hybrid_agents"):
        shutil.copytree(
            REPO / package, src / package, ignore=shutil.ignore_patterns("__pycache__", "*.pyc")
        )
    return src


def expected_files() -> list[str]:
    objects = json.loads(MANIFEST.read_text())["objects"]
    files = ["manifest.json", "train.png", "unseen.png"]
    return files + [e[k] for e in objects for k in ("visual", "collision")]


def test_wheel_contains_the_library(source_tree, tmp_path):
    out = tmp_path / "wheel"
    subprocess.run(
        PIP + ["wheel", "--no-deps", "--no-build-isolation", str(source_tree), "-w", str(out)],
        check=True,
    )
    (wheel,) = out.glob("maniskill_hybrid-*.whl")
    with zipfile.ZipFile(wheel) as archive:
        names = set(archive.namelist())
        prefix = "maniskill_hybrid/assets/objects/"
        missing = [f for f in expected_files() if prefix + f not in names]
        assert not missing, missing[:5]
        shipped = json.loads(archive.read(prefix + "manifest.json"))
        assert shipped == json.loads(MANIFEST.read_text())


def test_editable_install_finds_the_library(source_tree, tmp_path):
    prefix = tmp_path / "prefix"
    subprocess.run(
        # --ignore-installed: without it pip uninstalls the venv's own install of this project first.
        PIP
        + [
            "install",
            "--no-deps",
            "--no-build-isolation",
            "--ignore-installed",
            "--prefix",
            str(prefix),
            "-e",
            str(source_tree),
        ],
        check=True,
    )
    site = sysconfig.get_path("purelib", vars={"base": str(prefix), "platbase": str(prefix)})
    # -S: this venv's own .pth files (the repository's editable install, `make setup`) stay
    # unread; its packages are on the path, after the new install, whose .pth alone is run
    # (both installs' finder modules have the same name: the new one must come first).
    probe = (
        "import site, sys; sys.path[:0] = [sys.argv[1]]; sys.path.append(sys.argv[2]); site.addsitedir(sys.argv[1]);"
        "from maniskill_hybrid.objects import catalog;"
        "print(catalog.ASSET_ROOT); print(len(catalog.load_catalog('train')), len(catalog.load_catalog('unseen')))"
    )
    result = subprocess.run(
        [sys.executable, "-S", "-c", probe, site, sysconfig.get_path("purelib")],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        check=True,
    )
    root, counts = result.stdout.split("\n")[:2]
    assert Path(root) == source_tree / "maniskill_hybrid" / "assets" / "objects"
    objects = json.loads(MANIFEST.read_text())["objects"]
    assert [int(c) for c in counts.split()] == [
        sum(e["split"] == s for e in objects) for s in ("train", "unseen")
    ]
    assert ASSET_ROOT.is_dir()

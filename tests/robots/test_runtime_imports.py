"""The runtime never imports the offline build tools (maniskill_hybrid.tools)."""

from __future__ import annotations

import ast
import subprocess
import sys


def _tools_loaded(code: str) -> list[str]:
    """The maniskill_hybrid.tools modules loaded after running ``code`` in a fresh interpreter."""
    probe = (
        code
        + "; import sys; print([m for m in sys.modules if m.startswith('maniskill_hybrid.tools')])"
    )
    result = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, check=True
    )
    return ast.literal_eval(result.stdout.strip().splitlines()[-1])


def test_importing_the_package_loads_no_tool():
    assert _tools_loaded("import maniskill_hybrid") == []


def test_loading_the_ur5e_description_loads_no_tool():
    """The UR5e's URDF is processed at run time: that path stays out of the tools too."""
    assert (
        _tools_loaded(
            "import maniskill_hybrid; from maniskill_hybrid.robots.ur5e import ur5e_urdf_path; ur5e_urdf_path()"
        )
        == []
    )

"""The pybullet module, imported once, and a guard that keeps its C-level chatter off stdout.

pybullet prints its build time on import and a warning per URDF link without an inertial
straight to the process's file descriptors, past Python's ``sys.stdout``.
"""

from __future__ import annotations

import contextlib
import os
import sys


@contextlib.contextmanager
def quiet():
    """Send file descriptors 1 and 2 to /dev/null for the duration (C-level prints too)."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        os.dup2(null, 2)
        yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, null):
            os.close(fd)


try:
    with quiet():
        import pybullet as pb
except ModuleNotFoundError:  # the optional extra
    raise ModuleNotFoundError(
        "The PyBullet tasks need pybullet: pip install 'maniskill-hybrid[bullet]'"
    ) from None

__all__ = ["pb", "quiet"]

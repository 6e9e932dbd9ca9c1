"""The pool's world surface points: the object's local sample carried by its current pose."""

from __future__ import annotations

import numpy as np
import torch
from scipy.spatial.transform import Rotation

from .conftest import make


def test_surface_points_and_normals_follow_the_object_pose():
    env = make("HybridPick-v1", pool_size=4)
    try:
        env.reset(seed=3)
        pool = env.unwrapped.pool
        target = pool.chosen[:, 0]
        pose = pool.raw_pose_of(target)
        points, normals = pool.surface_of(target, pose, normals=True)
        k = int(target[0])
        wxyz = pose[0, 3:].numpy()
        rot = Rotation.from_quat([*wxyz[1:], wxyz[0]]).as_matrix()  # scipy: x, y, z, w
        local_p = pool.local_points[0, k].numpy()
        local_n = pool.local_normals[0, k].numpy()
        np.testing.assert_allclose(
            points[0].numpy(), local_p @ rot.T + pose[0, :3].numpy(), atol=1e-5
        )
        np.testing.assert_allclose(normals[0].numpy(), local_n @ rot.T, atol=1e-5)
        assert points.shape == (1, local_p.shape[0], 3)
        # The yaw of the deal is not the identity, so the check above is not vacuous.
        assert not np.allclose(rot, np.eye(3), atol=1e-3)
        assert torch.isfinite(points).all()
    finally:
        env.close()

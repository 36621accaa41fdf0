"""Collision geometry of a robot model: meshes become their real convex hulls."""

from __future__ import annotations

from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from tests.conftest import robot

Z1 = str(Path(__file__).resolve().parents[1] / "data" / "z1.yaml")


def test_meshes_become_their_convex_hulls() -> None:
    """Each of the Z1's two gripper meshes becomes a convex set that contains every mesh vertex, made
    of mesh vertices only, fewer of them (the stator's 21,745 STL points were all kept as its 'hull';
    its real hull has 3,193)."""
    model = robot(Z1)
    meshes = pin.buildGeomFromUrdf(
        pin.buildModelFromUrdf(str(model.module.urdf_path)),
        str(model.module.urdf_path),
        pin.GeometryType.COLLISION,
        package_dirs=[str(p) for p in model.module.package_paths],
    )
    checked = 0
    for obj in meshes.geometryObjects:
        if not isinstance(obj.geometry, coal.BVHModelBase):
            continue
        vertices = np.asarray(obj.geometry.vertices())
        hull = model.geometry_model.geometryObjects[model.geometry_model.getGeometryId(obj.name)].geometry
        assert isinstance(hull, coal.ConvexBase)
        points = np.asarray(hull.points())
        normals, offsets = np.asarray(hull.normals()), np.asarray(hull.offsets()).ravel()
        assert len(normals) > 0  # a face for each facet: n·x + offset ≤ 0 inside
        for chunk in np.array_split(vertices, 50):  # every mesh vertex inside every face
            assert np.max(chunk @ normals.T + offsets) <= 1e-9
        on_mesh = set(map(tuple, vertices))
        off_mesh = [p for p in map(tuple, points) if p not in on_mesh]
        assert not off_mesh, off_mesh[:3]
        assert len(points) < len(vertices), (obj.name, len(points), len(vertices))
        checked += 1
    assert checked == 2

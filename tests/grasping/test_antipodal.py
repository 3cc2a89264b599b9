"""Antipodal grasps for the 2FG7: widths, friction cones, collisions and the table."""

import numpy as np
import pytest
import trimesh

from handover.grasping.antipodal import GraspSearchConfig, GripperGeometry, evaluate_grasps, sample_antipodal_grasps
from handover.objects import load_object
from handover.types import ObjectPointCloud


def _box_cloud(size_m, n=3000, seed=0, usage_x_above=None) -> ObjectPointCloud:
    mesh = trimesh.creation.box(extents=size_m)
    mesh.apply_translation([0, 0, size_m[2] / 2])
    points, faces = trimesh.sample.sample_surface(mesh, n, seed=seed)
    usage = points[:, 0] > usage_x_above if usage_x_above is not None else np.zeros(n, bool)
    return ObjectPointCloud("box", points, mesh.face_normals[faces], usage.astype(int), ("rest", "usage"), usage)


def test_a_30_mm_box_fits_the_inward_mounting_at_its_true_width():
    cloud = _box_cloud([0.10, 0.03, 0.06])
    grasps, _ = sample_antipodal_grasps(cloud, GripperGeometry.for_mounting("inward"))
    assert len(grasps) >= 100
    widths = np.array([g.width_m for g in grasps])
    assert np.all((widths > 0.001) & (widths < 0.039))
    assert np.any(np.abs(widths - 0.03) < 0.002)
    for g in grasps[:20]:
        R = g.X_OG[:3, :3]
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-9) and np.linalg.det(R) > 0


def test_an_object_wider_than_the_fingers_open_has_no_grasp_and_says_why():
    cloud = _box_cloud([0.10, 0.10, 0.10])
    grasps, reasons = sample_antipodal_grasps(cloud, GripperGeometry.for_mounting("inward"))
    assert grasps == []
    assert reasons.get("wider than the fingers open", 0) > 0


def test_usage_region_is_never_touched_when_avoided():
    cloud = _box_cloud([0.12, 0.03, 0.03], usage_x_above=0.0)
    grasps, _ = sample_antipodal_grasps(cloud, GripperGeometry.for_mounting("inward"), GraspSearchConfig(avoid_usage_region=True))
    assert grasps
    for g in grasps:
        # Contacts lie in the pads' footprint: |y| < 16 mm around the TCP along the box.
        assert g.X_OG[0, 3] < 0.0 + 1e-9 or abs(g.X_OG[0, 3]) > 0.016


def test_table_picks_keep_the_gripper_above_the_table():
    obj = load_object("knife")
    cloud = obj.sample_point_cloud(2048, 0)
    gripper = GripperGeometry.for_mounting("inward")
    X_WO = np.eye(4)
    grasps, _ = sample_antipodal_grasps(cloud, gripper, GraspSearchConfig(max_approach_up_component=0.3), X_SO=X_WO)
    assert grasps
    corners = gripper.box_corners_G(gripper.max_width_m)
    for g in grasps:
        z = (g.X_OG[:3, :3] @ corners.T).T[:, 2] + g.X_OG[2, 3]
        assert z.min() >= GraspSearchConfig.support_clearance_m - 1e-9
        assert g.X_OG[2, 2] <= 0.3


def test_a_thin_shaft_on_the_table_is_held_level_low_on_the_pads_not_at_their_tips():
    # A closing axis tilted with the sampled normal drops the outer fingertip onto the table
    # first: a screwdriver's 6 mm shaft was then held 3 mm from the pads' ends and squeezed out.
    obj = load_object("screwdriver")
    cloud = obj.sample_point_cloud(1024, 0)
    gripper = GripperGeometry.for_mounting("inward")
    config = GraspSearchConfig(num_seed_points=400, num_approach_angles=8, max_approach_up_component=0.3)
    grasps, _ = sample_antipodal_grasps(cloud, gripper, config, X_SO=np.eye(4))
    shaft = [g for g in grasps if g.width_m < 0.008]  # the 6 mm shaft, not the 14 mm ferrule

    def inset_m(g):  # the contacts' least height above the pads' free end, along the approach
        tips = g.X_OG[:3, 3] + g.X_OG[:3, 2] * gripper.pad_half_z_m
        return float(np.min((tips - g.contact_points_O_m) @ g.X_OG[:3, 2]))

    level = [inset_m(g) for g in shaft if abs(g.X_OG[2, 0]) < 1e-6]
    tilted = [inset_m(g) for g in shaft if abs(g.X_OG[2, 0]) >= 1e-6]
    assert level and max(level) >= 0.008
    assert not tilted or max(tilted) < max(level)


def test_evaluation_rejects_a_grasp_through_the_object():
    cloud = _box_cloud([0.03, 0.03, 0.2])
    X = np.eye(4)
    X[:3, 3] = [0, 0, 0.1]  # TCP inside a tall post, approaching along +z: the body hits it
    ev = evaluate_grasps(X[None], cloud, GripperGeometry.for_mounting("inward"))
    assert not ev.ok[0]
    assert "collides" in ev.reason[0]


def test_judging_a_seed_s_grasps_together_gives_what_judging_each_alone_does(monkeypatch):
    # The sampler hands the evaluator one seed's approach angles and offsets as a group,
    # which culls the points once for all of them: the answers must be the same.
    obj = load_object("toothbrush")
    cloud = obj.sample_point_cloud(1024, 0)
    gripper = GripperGeometry.for_mounting("inward")
    captured = {}
    import handover.grasping.antipodal as antipodal

    judge = antipodal.evaluate_grasps

    def capture(X, *args, **kwargs):
        captured["X"], captured["group_start"] = X, kwargs.get("group_start")
        return judge(X, *args, **kwargs)

    monkeypatch.setattr(antipodal, "evaluate_grasps", capture)
    grasps, _ = sample_antipodal_grasps(cloud, gripper, GraspSearchConfig(num_seed_points=60), X_SO=np.eye(4))
    X, groups = captured["X"], captured["group_start"]
    assert groups is not None and len(groups) == 61 and grasps
    together = judge(X, cloud, gripper, GraspSearchConfig(), np.eye(4), group_start=groups)
    alone = judge(X, cloud, gripper, GraspSearchConfig(), np.eye(4))
    assert np.array_equal(together.reason, alone.reason)
    assert together.ok.sum() == len(grasps)
    for field in ("X_OG", "width_m", "quality", "contact_points_O_m", "contact_patch_radius_m"):
        assert np.allclose(getattr(together, field), getattr(alone, field), atol=1e-12), field


def test_a_blade_held_by_its_thin_edges_is_refused_and_a_handle_of_the_same_width_is_not():
    # From above, closing across 24 mm: on a 2 mm blade lying flat the pads press on an
    # edge (they flipped a knife's blade out in the simulation); a 16 mm handle is a face.
    gripper = GripperGeometry.for_mounting("inward")
    X = np.diag([1.0, -1.0, -1.0, 1.0])  # approach down (-z), closing along x
    for height, thin in ((0.002, True), (0.016, False)):
        cloud = _box_cloud([0.024, 0.10, height], n=6000)
        X[:3, 3] = [0.0, 0.0, height / 2 + gripper.pad_half_z_m - 0.004]  # the pads reach below the middle
        ev = evaluate_grasps(X[None], cloud, gripper)
        assert ev.ok[0] != thin, ev.reason[0]
        if thin:
            assert "too thin" in ev.reason[0]

"""The differentiable geometry the data engine and the refiner share."""

import numpy as np
import torch

from handover.hand import check_pose, get_hand_model
from handover.hand import limits as hand_limits
from handover.hand import rotations as rot
from handover.imagery.geometry import (
    SdfGrid,
    anatomical_to_local_rotations,
    bounded_angles,
    cloud_signed_distance,
    contact_surfaces,
    unbounded_from_angles,
)
from handover.objects import load_object
from handover.types import Hand


def test_bounded_angles_never_leave_the_joint_limits():
    free = torch.randn(64, 15, 3) * 10.0
    angles = bounded_angles(free).numpy()
    lim = hand_limits.LIMITS_RAD[1:]
    assert (angles >= lim[..., 0]).all() and (angles <= lim[..., 1]).all()
    back = bounded_angles(unbounded_from_angles(torch.as_tensor(angles)))
    np.testing.assert_allclose(back.numpy(), angles, atol=1e-3)


def test_torch_anatomical_rotations_match_the_numpy_limits_module():
    rng = np.random.default_rng(0)
    lim = hand_limits.LIMITS_RAD[1:]
    for side in (Hand.RIGHT, Hand.LEFT):
        angles = rng.uniform(lim[..., 0], lim[..., 1])
        full = np.vstack([np.zeros((1, 3)), angles])
        theta = hand_limits.anatomical_angles_to_theta(full, side)
        r = anatomical_to_local_rotations(torch.as_tensor(angles[None], dtype=torch.float64), side)[0]
        np.testing.assert_allclose(r.numpy(), rot.axis_angle_to_matrix_np(theta[1:]), atol=1e-5)  # float32 axes
        assert check_pose(theta, side) == []


def test_sdf_grid_follows_the_analytic_distance():
    obj = load_object("cup")
    grid = SdfGrid(obj)
    rng = np.random.default_rng(1)
    lo, hi = obj.bounds_O_m
    p = rng.uniform(lo - 0.02, hi + 0.02, (500, 3))
    exact = obj.signed_distance(p)
    approx = grid(torch.as_tensor(p, dtype=torch.float32)).numpy()
    near = np.abs(exact) < 0.03
    assert np.median(np.abs(approx[near] - exact[near])) < 1e-3


def test_cloud_signed_distance_is_negative_inside_and_positive_outside():
    obj = load_object("can")
    cloud = obj.sample_point_cloud(2048, 0)
    inside = torch.tensor([[[0.0, 0.0, 0.05]]])
    outside = torch.tensor([[[0.0, 0.0, 0.2]]])
    pts, nrm = torch.as_tensor(cloud.points_O_m), torch.as_tensor(cloud.normals_O)
    assert cloud_signed_distance(inside.double(), pts, nrm)[0].item() < -0.02
    assert abs(cloud_signed_distance(outside.double(), pts, nrm)[0].item() - 0.085) < 0.01


def test_contact_surfaces_face_the_palm_side():
    model = get_hand_model(Hand.RIGHT)
    s = contact_surfaces()
    v = model.v_template.numpy()
    # In the rest pose the palm faces +z: the palm's contact vertices lie on the +z side.
    assert v[s.palm, 2].mean() > v[:, 2].mean()
    assert set(s.tips) == {"thumb", "index", "middle", "ring", "pinky"}
    assert all(len(ids) > 3 for ids in s.tips.values())


def test_hand_layer_skins_a_vertex_subset_like_the_whole_hand():
    model = get_hand_model(Hand.LEFT)
    theta = torch.randn(3, 16, 3) * 0.3
    ids = torch.tensor([0, 5, 300, 777])
    full = model.forward(theta)
    part = model.forward(theta, vertex_ids=ids)
    torch.testing.assert_close(part.vertices, full.vertices[:, ids])
    torch.testing.assert_close(part.keypoints, full.keypoints)


def test_nearest_point_distance_matches_the_dense_minimum_in_value_and_gradient():
    from handover.imagery.geometry import nearest_point_distance

    gen = torch.Generator().manual_seed(0)
    query0 = torch.rand(3, 40, 3, generator=gen)
    weights = torch.rand(3, 40, generator=gen)
    for point_sets in (1, 3):  # one set for every query (a k-d tree), or one per batch entry
        points0 = torch.rand(point_sets, 60, 3, generator=gen)
        results = []
        for fast in (True, False):
            query, points = query0.clone().requires_grad_(True), points0.clone().requires_grad_(True)
            if fast:
                dist, idx = nearest_point_distance(query, points)
            else:
                dist, idx = torch.cdist(query, points.expand(3, -1, -1)).min(dim=-1)
            (weights * dist).sum().backward()
            results.append((dist.detach(), idx, query.grad, points.grad))
        (d_fast, i_fast, gq_fast, gp_fast), (d_dense, i_dense, gq_dense, gp_dense) = results
        assert torch.equal(i_fast, i_dense)
        torch.testing.assert_close(d_fast, d_dense, atol=1e-5, rtol=0)  # cdist itself is good to ~5e-6 here
        torch.testing.assert_close(gq_fast, gq_dense, atol=1e-4, rtol=0)
        torch.testing.assert_close(gp_fast, gp_dense, atol=1e-4, rtol=0)

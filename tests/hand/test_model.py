"""The open hand model: layout, closed mesh, anthropometric size, mirror symmetry,
shape space, differentiability and speed."""

import time

import numpy as np
import pytest
import torch
import trimesh

from handover.hand import KEYPOINT_NAMES, get_hand_model, mirror_axis_angle, mirror_points, pose_hand
from handover.hand import rotations as rot
from handover.hand.mesh import PART_NAMES
from handover.types import Hand, HandPose


@pytest.fixture(scope="module")
def right():
    return get_hand_model(Hand.RIGHT)


@pytest.fixture(scope="module")
def left():
    return get_hand_model(Hand.LEFT)


def _random_theta(batch, rng, scale=0.4):
    return torch.as_tensor(rng.standard_normal((batch, 16, 3)) * scale, dtype=torch.float32)


def test_keypoint_layout(right):
    assert len(KEYPOINT_NAMES) == 21
    assert KEYPOINT_NAMES[:16] == right.joint_names
    assert KEYPOINT_NAMES[0] == "wrist" and KEYPOINT_NAMES[1] == "index_mcp" and KEYPOINT_NAMES[13] == "thumb_cmc"
    assert KEYPOINT_NAMES[16:] == ("thumb_tip", "index_tip", "middle_tip", "ring_tip", "pinky_tip")
    assert right.parents == (-1, 0, 1, 2, 0, 4, 5, 0, 7, 8, 0, 10, 11, 0, 13, 14)
    out = right(torch.zeros(16, 3))
    assert out.vertices.shape == (1, 778, 3) and out.joints.shape == (1, 16, 3) and out.keypoints.shape == (1, 21, 3)
    assert right.num_vertices == 778
    # Fingertip keypoints are the tip vertices, each the most distal point of its digit.
    tips = out.keypoints[0, 16:]
    assert torch.equal(tips, out.vertices[0, right.fingertip_ids])
    assert torch.equal(out.keypoints[0, :16], out.joints[0])
    parts = right.part_ids[right.fingertip_vertex_ids]
    assert [PART_NAMES[p] for p in parts] == ["thumb_distal", "index_distal", "middle_distal", "ring_distal", "pinky_distal"]


def test_mesh_is_closed_and_outward(right):
    v = right(torch.zeros(1, 16, 3)).vertices[0].numpy()
    mesh = trimesh.Trimesh(v, right.faces, process=False)
    assert mesh.is_watertight and mesh.is_winding_consistent
    components = mesh.split(only_watertight=False)
    assert len(components) == 6  # palm + 5 digits
    for c in components:
        assert c.is_watertight and c.volume > 0  # positive volume: normals point out
    # The left hand's mirrored mesh is closed and outward too (its winding is flipped).
    lv = get_hand_model("left")(torch.zeros(16, 3)).vertices[0].numpy()
    lmesh = trimesh.Trimesh(lv, get_hand_model("left").faces, process=False)
    assert lmesh.is_watertight and lmesh.volume > 0


def test_rest_pose_conventions_and_size(right):
    out = right(torch.zeros(16, 3))
    kp = out.keypoints[0].numpy()
    v = out.vertices[0].numpy()
    np.testing.assert_allclose(kp[0], 0.0, atol=1e-7)  # wrist at the origin
    length = np.linalg.norm(kp[18] - kp[0])
    assert 0.18 <= length <= 0.19, length
    palm = v[right.part_ids == 0]
    breadth = np.ptp(palm[:, 1])
    assert 0.08 <= breadth <= 0.09, breadth
    # Fingers along +x, right thumb on −y, palm centre region on the +z (palmar) side.
    assert kp[18, 0] > 0.18 and kp[16, 1] < -0.05
    palm_centre = v[right.palm_center_ids]
    assert len(palm_centre) >= 8 and (palm_centre[:, 2] > 0.01).all()


def test_beta0_scales_monotonically(right):
    lengths, breadths = [], []
    for b0 in (-2.0, -1.0, 0.0, 1.0, 2.0):
        beta = torch.zeros(10)
        beta[0] = b0
        out = right(torch.zeros(16, 3), beta=beta)
        kp, v = out.keypoints[0].numpy(), out.vertices[0].numpy()
        lengths.append(np.linalg.norm(kp[18] - kp[0]))
        breadths.append(np.ptp(v[right.part_ids == 0][:, 1]))
    assert np.all(np.diff(lengths) > 0) and np.all(np.diff(breadths) > 0)
    np.testing.assert_allclose(lengths[3] / lengths[2], 1.05, rtol=1e-4)  # β0 = 1 ≈ +5 %
    # β1 widens the palm without changing the length; β2 keeps the length too.
    base = right(torch.zeros(16, 3))
    for k in (1, 2):
        beta = torch.zeros(10)
        beta[k] = 1.0
        out = right(torch.zeros(16, 3), beta=beta)
        np.testing.assert_allclose(
            np.linalg.norm(out.keypoints[0, 18] - out.keypoints[0, 0]), lengths[2], rtol=1e-3
        )
    beta = torch.zeros(10)
    beta[1] = 1.0
    wide = right(torch.zeros(16, 3), beta=beta).vertices[0].numpy()
    assert np.ptp(wide[right.part_ids == 0][:, 1]) > np.ptp(base.vertices[0].numpy()[right.part_ids == 0][:, 1]) + 0.004


def test_left_is_mirror_of_right(right, left):
    rng = np.random.default_rng(4)
    theta_r = _random_theta(8, rng)
    t_r = torch.as_tensor(rng.standard_normal((8, 3)) * 0.2, dtype=torch.float32)
    beta = torch.as_tensor(rng.standard_normal((8, 10)), dtype=torch.float32)
    out_r = right(theta_r, t_r, beta)
    out_l = left(mirror_axis_angle(theta_r), mirror_points(t_r), beta)
    assert torch.allclose(out_l.vertices, mirror_points(out_r.vertices), atol=2e-6)
    assert torch.allclose(out_l.keypoints, mirror_points(out_r.keypoints), atol=2e-6)
    # The left thumb is on +y at rest.
    assert left(torch.zeros(16, 3)).keypoints[0, 16, 1] > 0.05


def test_translation_and_root_rotation(right):
    rng = np.random.default_rng(5)
    theta = _random_theta(4, rng)
    t = torch.as_tensor(rng.standard_normal((4, 3)), dtype=torch.float32)
    moved = right(theta, t)
    still = right(theta)
    assert torch.allclose(moved.vertices, still.vertices + t[:, None], atol=1e-6)
    assert torch.allclose(moved.joints[:, 0], t, atol=1e-6)  # t is the wrist position
    # A root-only rotation rotates the rest hand rigidly about the wrist.
    root = torch.zeros(1, 16, 3)
    root[0, 0] = torch.tensor([0.3, -0.5, 0.9])
    R = rot.axis_angle_to_matrix(root[0, 0])
    rest = right(torch.zeros(1, 16, 3)).vertices[0]
    assert torch.allclose(right(root).vertices[0], rest @ R.T, atol=1e-6)


def test_6d_input_matches_axis_angle(right):
    theta = _random_theta(5, np.random.default_rng(6))
    a = right(theta)
    b = right(rot.axis_angle_to_rotation_6d(theta), rotation="6d")
    assert torch.allclose(a.vertices, b.vertices, atol=1e-5)
    with pytest.raises(ValueError):
        right(theta, rotation="quaternion")
    with pytest.raises(ValueError):
        right(theta, rotation="6d")


def test_pose_hand_numpy_helper(right):
    pose = HandPose(side=Hand.RIGHT, theta_rad=np.zeros((16, 3)), translation_m=np.array([0.5, 0.0, 0.2]))
    v, kp = pose_hand(pose)
    assert v.shape == (778, 3) and kp.shape == (21, 3) and v.dtype == np.float64
    np.testing.assert_allclose(kp[0], [0.5, 0.0, 0.2], atol=1e-9)
    with pytest.raises(ValueError, match="left"):
        right.pose_hand(HandPose(side=Hand.LEFT, theta_rad=np.zeros((16, 3)), translation_m=np.zeros(3)))


@pytest.mark.parametrize("rotation", ["axis_angle", "6d"])
def test_gradients_reach_all_inputs_and_adam_fits_keypoints(right, rotation):
    torch.manual_seed(0)
    target = right(_random_theta(1, np.random.default_rng(7), 0.3), torch.tensor([[0.05, -0.02, 0.1]])).keypoints
    theta0 = torch.zeros(1, 16, 3)
    theta = (rot.axis_angle_to_rotation_6d(theta0) if rotation == "6d" else theta0).clone().requires_grad_()
    t = torch.zeros(1, 3, requires_grad=True)
    beta = torch.zeros(1, 10, requires_grad=True)
    opt = torch.optim.Adam([theta, t, beta], lr=0.02)
    losses = []
    for _ in range(30):
        opt.zero_grad()
        loss = ((right(theta, t, beta, rotation=rotation).keypoints - target) ** 2).sum(-1).mean()
        loss.backward()
        for p in (theta, t, beta):
            assert p.grad is not None and torch.isfinite(p.grad).all() and p.grad.abs().sum() > 0
        opt.step()
        losses.append(loss.item())
    assert losses[-1] < 0.3 * losses[0]


def test_double_precision_input(right):
    out = right(torch.zeros(2, 16, 3, dtype=torch.float64))
    assert out.vertices.dtype == torch.float64


@pytest.fixture
def one_thread():
    # One intra-op thread: on a shared 2-core machine a second, busy core makes torch's
    # 2-thread pool wait on every small op (measured 60+ ms instead of 2 ms); one thread
    # is immune and already meets the 2-core targets.
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def test_speed(right, one_thread):
    theta = _random_theta(64, np.random.default_rng(8))

    def best_ms(x, repeats=5, calls=5):
        # The best of several short runs: other processes on a shared 2-core machine
        # only ever make a run slower.
        with torch.no_grad():
            right(x)
            runs = []
            for _ in range(repeats):
                start = time.perf_counter()
                for _ in range(calls):
                    right(x)
                runs.append((time.perf_counter() - start) / calls * 1e3)
        return min(runs)

    batch_ms, single_ms = best_ms(theta), best_ms(theta[:1])
    # Targets: 20 ms and 2 ms (measured ≈ 2 ms and 0.4 ms); headroom for a busy machine.
    assert batch_ms < 60 and single_ms < 6, (batch_ms, single_ms)

import math

import numpy as np
import torch

from handover.hand import get_hand_model
from handover.hand import rotations as rot
from handover.perception import perceive_hand
from handover.perception.hand_fitting import hand_forward


def _angle_deg(a, b):
    return math.degrees(math.acos(np.clip(np.dot(a, b) / np.linalg.norm(a) / np.linalg.norm(b), -1.0, 1.0)))


def test_fast_forward_matches_the_hand_model():
    model = get_hand_model("right")
    g = torch.Generator().manual_seed(0)
    theta = torch.randn(3, 16, 3, generator=g) * 0.4
    t = torch.randn(3, 3, generator=g)
    beta = torch.randn(3, 10, generator=g)
    out = model(theta, t, beta)
    v, kp = hand_forward(model, rot.axis_angle_to_matrix(theta), t, beta)
    assert torch.allclose(v, out.vertices, atol=1e-6) and torch.allclose(kp, out.keypoints, atol=1e-6)


def test_fit_on_rendered_hands_meets_the_targets(rendered_hands):
    c_err, d_err, p_err = [], [], []
    for rh, views in rendered_hands:
        obs = perceive_hand(views)
        assert obs.found, obs.reason
        assert obs.side == rh.side, (rh.side, rh.grasp_type, obs.reason)
        assert obs.keypoints_W_m.shape == (21, 3)
        assert obs.pose.side == rh.side and obs.pose.theta_rad.shape == (16, 3)
        assert obs.fit_quality > 0.8 and obs.fit_rmse_m < 0.008 and obs.num_points > 500
        assert not obs.frame.degenerate
        assert obs.latency_s > 0.0  # timed: the benchmark counts it in the computation
        c_err.append(np.linalg.norm(obs.frame.center_m - rh.frame.center_m))
        d_err.append(_angle_deg(obs.frame.direction, rh.frame.direction))
        p_err.append(_angle_deg(obs.frame.palm_normal, rh.frame.palm_normal))
        # the frame is the pose's frame: R = [d, p x d, p]
        R = obs.frame.R
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-9) and np.linalg.det(R) > 0
    assert np.mean(c_err) < 0.01, c_err
    assert np.mean(d_err) < 8.0, d_err
    assert np.mean(p_err) < 12.0, p_err


def test_single_view_works(rendered_hands):
    rh, views = rendered_hands[0]
    obs = perceive_hand(views[0])
    assert obs.found and obs.num_points > 100

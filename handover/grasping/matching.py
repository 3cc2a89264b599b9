"""Hand pose matching (the paper's section III.C): carry the imagined handover
configuration onto the perceived receiving hand.

Each hand frame is (c, d, p): centre, direction (wrist to middle fingertip), palm
normal, with R = [d, p x d, p] after making p orthogonal to d. The transform

    H = [R2 R1^T, c2 - R2 R1^T c1; 0, 1]

maps the imagined hand (1, in the object frame O) onto the real one (2, in the world W),
so the gripper's handover pose is X_WG = H X_OG and the object's pose is X_WO = H.

The paper writes the gripper's orientation as q_hat = q0 (x) q(R2 R1^T). Composing on the
right applies the rotation in the gripper's own frame; a rotation expressed in the world,
as R2 R1^T is, composes on the left: q_hat = q(R2 R1^T) (x) q0, i.e. R_hat = R2 R1^T R0,
which is what X_WG = H X_OG gives. We implement the latter (the two agree only when
R2 R1^T and R0 commute).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from handover.hand import frame_from_vectors
from handover.hand.rotations import axis_angle_to_matrix_np, matrix_to_axis_angle_np
from handover.types import HandFrame, HandoverPlacement


def hand_frame_from_vectors(center_m, direction, palm_normal) -> HandFrame:
    """(c, d, p) -> HandFrame with R = [d, p x d, p] (p made orthogonal to d)."""
    return frame_from_vectors(np.asarray(center_m, float), np.asarray(direction, float), np.asarray(palm_normal, float))


def matching_transform(imagined: HandFrame, real: HandFrame) -> np.ndarray:
    """H (4x4) taking the imagined hand frame onto the real one. A degenerate frame still
    has a valid rotation (a fallback axis); its `degenerate` flag says so to the caller."""
    R = real.R @ imagined.R.T
    H = np.eye(4)
    H[:3, :3] = R
    H[:3, 3] = np.asarray(real.center_m) - R @ np.asarray(imagined.center_m)
    return H


def place_handover(imagined: HandFrame, real: HandFrame, X_OG: np.ndarray) -> HandoverPlacement:
    """The world poses of the gripper and the object for a grasp X_OG (object frame)."""
    H = matching_transform(imagined, real)
    return HandoverPlacement(H=H, X_WG=H @ np.asarray(X_OG, float), X_WO=H.copy())


def transform_position_and_quaternion(H: np.ndarray, p0: np.ndarray, q0_wxyz: np.ndarray):
    """The paper's p_hat = R p0 + (c2 - R c1) and the orientation rotated in the world
    frame, q_hat = q(R) (x) q0 (see the module docstring), quaternions as (w, x, y, z)."""
    R = H[:3, :3]
    p_hat = R @ np.asarray(p0, float) + H[:3, 3]
    q_hat = _quat_multiply(_quat_from_matrix(R), np.asarray(q0_wxyz, float))
    return p_hat, q_hat / np.linalg.norm(q_hat)


def _quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


def _quat_from_matrix(R: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(R).as_quat()
    return np.array([w, x, y, z])


def turned_imagined_hand(hand, X_O: np.ndarray):
    """The imagined hand moved by ``X_O`` (4x4, in the object's frame O): where it holds
    the object once the object is turned by one of its symmetries (``object_symmetries``),
    the same contacts on the same parts. Its surface, keypoints, hand frame and pose move
    together (the pose's root turns about the root joint, as the hand model poses it)."""
    X = np.asarray(X_O, float)
    R, t = X[:3, :3], X[:3, 3]
    f = hand.frame_O
    frame = dataclasses.replace(f, center_m=R @ f.center_m + t, direction=R @ f.direction,
                                palm_normal=R @ f.palm_normal, R=R @ f.R)
    pose = hand.pose_O
    root_joint = np.asarray(hand.keypoints_O_m[0], float) - pose.translation_m  # the shaped hand's, unposed
    theta = np.array(pose.theta_rad, float)
    theta[0] = matrix_to_axis_angle_np(R @ axis_angle_to_matrix_np(theta[0]))
    pose = dataclasses.replace(pose, theta_rad=theta, translation_m=R @ (root_joint + pose.translation_m) + t - root_joint)
    return dataclasses.replace(hand, pose_O=pose, vertices_O_m=hand.vertices_O_m @ R.T + t,
                               keypoints_O_m=hand.keypoints_O_m @ R.T + t, frame_O=frame)

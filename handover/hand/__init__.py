"""The project's open hand model: MANO-shaped parameters (θ 16×3, t, β 10), our own
template and skeleton from published anthropometry, hand frames, joint limits and
receiving poses. Pure torch + numpy (no Drake).

Conventions (details in ``skeleton``): rest pose with the wrist at the origin, fingers
along +x, palm normal +z, right thumb on −y; the left hand is the mirror image through
the x–z plane (ω ↦ (−ωx, ωy, −ωz)). 778 vertices; 21 keypoints = 16 joints in MANO order
then the fingertips thumb, index, middle, ring, pinky (``KEYPOINT_NAMES``).
"""

from handover.hand.frame import (
    RECEIVING_POINT_OFFSET_M, compute_hand_frame, frame_from_vectors, palm_centre_from_keypoints, palm_normal_from_keypoints,
    receiving_point,
)
from handover.hand.limits import (
    JOINT_LIMITS_DEG,
    JointLimitError,
    JointLimitViolation,
    anatomical_angles_to_theta,
    check_pose,
    clamp_pose,
    theta_to_anatomical_angles,
    validate_pose,
)
from handover.hand.mano_loader import ManoFileError, load_mano_data, mano_pca_to_axis_angle
from handover.hand.mesh import PART_NAMES
from handover.hand.model import (
    KEYPOINT_NAMES,
    HandModel,
    HandOutput,
    get_hand_model,
    mirror_axis_angle,
    mirror_points,
    pose_hand,
)
from handover.hand.receiving import (
    WRIST_ANGLE_NAMES,
    WRIST_RANGES_DEG,
    ReceivingHand,
    finger_preset,
    nearest_receiving_type,
    receiving_hand_pose,
    sample_receiving_hand,
    wrist_rotation,
)
from handover.hand.skeleton import JOINT_NAMES, PARENTS, SHAPE_NAMES, TIP_ORDER

__all__ = [
    "JOINT_LIMITS_DEG",
    "JOINT_NAMES",
    "KEYPOINT_NAMES",
    "PARENTS",
    "PART_NAMES",
    "SHAPE_NAMES",
    "TIP_ORDER",
    "WRIST_ANGLE_NAMES",
    "WRIST_RANGES_DEG",
    "HandModel",
    "HandOutput",
    "JointLimitError",
    "JointLimitViolation",
    "ManoFileError",
    "ReceivingHand",
    "anatomical_angles_to_theta",
    "check_pose",
    "clamp_pose",
    "compute_hand_frame",
    "finger_preset",
    "frame_from_vectors",
    "get_hand_model",
    "load_mano_data",
    "mano_pca_to_axis_angle",
    "mirror_axis_angle",
    "mirror_points",
    "nearest_receiving_type",
    "palm_normal_from_keypoints",
    "pose_hand",
    "receiving_hand_pose",
    "sample_receiving_hand",
    "theta_to_anatomical_angles",
    "validate_pose",
    "wrist_rotation",
]

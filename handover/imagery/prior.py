"""The receiving-pose prior: an imagined receiving hand placed on the object's human-usage
region by geometry alone (no learning). It is the baseline the diffusion model is
compared with, and what grasp selection uses when no diffusion model is loaded.

The hand takes a power grasp around the usage region's principal axis: the axis runs
across the palm (index to little-finger knuckles), the palm faces the object from the side
closest to below it (a receiver holds a hand out palm up or sideways), the thumb points
towards the rest of the object (the working end of a tool), and the palm sits the
region's half-thickness away from the axis.
"""

from __future__ import annotations

import numpy as np
import torch

from handover.hand import compute_hand_frame, finger_preset, get_hand_model, palm_centre_from_keypoints
from handover.hand.rotations import matrix_to_axis_angle_np
from handover.types import Hand, HandPose, ImaginedHand, ReceivingGraspType

_INDEX_MCP, _MIDDLE_MCP, _PINKY_MCP, _WRIST = 1, 4, 7, 0


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def usage_region_geometry(object_model, num_points: int = 2048, seed: int = 0):
    """Centroid, principal axis, half-thickness of the usage region, and the direction
    from it towards the rest of the object (object frame)."""
    cloud = object_model.sample_point_cloud(num_points, seed)
    usage = cloud.points_O_m[cloud.usage_mask]
    rest = cloud.points_O_m[~cloud.usage_mask]
    centroid = usage.mean(axis=0)
    _, s, vt = np.linalg.svd(usage - centroid, full_matrices=False)
    axis = vt[0]
    radial = usage - centroid - np.outer((usage - centroid) @ axis, axis)
    half_thickness = float(np.percentile(np.linalg.norm(radial, axis=1), 90))
    towards_rest = _unit(rest.mean(axis=0) - centroid) if len(rest) else axis
    if towards_rest @ axis < 0:
        axis = -axis  # the axis points towards the working end
    return centroid, axis, half_thickness, towards_rest


def prior_imagined_hand(object_model, side: Hand | str, grasp_type: ReceivingGraspType | str = ReceivingGraspType.POWER) -> ImaginedHand:
    """An imagined receiving hand around the usage region, in the object frame."""
    side = Hand(side)
    model = get_hand_model(side)
    theta = finger_preset(grasp_type, side)
    with torch.no_grad():
        out = model.forward(torch.tensor(theta, dtype=torch.float64)[None])
    kp = out.keypoints[0].numpy()
    # The grip in the hand's rest frame: across the knuckles, in front of the palm.
    across = _unit(kp[_PINKY_MCP] - kp[_INDEX_MCP])  # index -> little finger
    palm_centre = palm_centre_from_keypoints(kp)
    palm_normal_local = np.array([0.0, 0.0, 1.0])  # rest convention: the palm faces +z
    finger_dir_local = _unit(kp[_MIDDLE_MCP] - kp[_WRIST])

    centroid, axis, half_thickness, _ = usage_region_geometry(object_model)
    # Palm facing the object from below where it can (the hand under the handle, palm up).
    up = np.array([0.0, 0.0, 1.0])
    p_obj = up - (up @ axis) * axis
    if np.linalg.norm(p_obj) < 0.3:  # a vertical handle: approach from the side
        side_dir = np.array([1.0, 0.0, 0.0])
        p_obj = side_dir - (side_dir @ axis) * axis
    p_obj = _unit(p_obj)
    # Thumb towards the working end: the little finger's side lies towards -axis for a
    # right hand ("across" runs index -> little finger), mirrored for the left.
    across_obj = -axis if side == Hand.RIGHT else axis
    # Rotation taking the hand's local (across, palm normal) onto the object's.
    A_local = np.column_stack([across, palm_normal_local, np.cross(across, palm_normal_local)])
    A_obj = np.column_stack([across_obj, p_obj, np.cross(across_obj, p_obj)])
    R = A_obj @ np.linalg.inv(A_local)
    U, _, Vt = np.linalg.svd(R)
    R = U @ Vt  # exact rotation (the local pair is only nearly orthogonal)
    # The palm surface sits half a thickness (plus the palm's own half thickness, ~12 mm)
    # below the axis; the grip centre slightly towards the fingers from the palm centre.
    grip_local = palm_centre + finger_dir_local * 0.015
    target = centroid - p_obj * (half_thickness + 0.012)
    t = target - R @ grip_local
    theta_O = theta.copy()
    theta_O[0] = matrix_to_axis_angle_np(R)
    pose = HandPose(side=side, theta_rad=theta_O, translation_m=t, beta=np.zeros(10))
    vertices, keypoints = model.pose_hand(pose)
    return ImaginedHand(
        side=side,
        pose_O=pose,
        vertices_O_m=vertices,
        keypoints_O_m=keypoints,
        frame_O=compute_hand_frame(vertices, keypoints, side),
        source="prior",
    )


class PriorImaginer:
    """The receiving-pose prior behind the same interface as ``HandImaginer`` (the
    baseline of the comparison, and what runs when no trained model is wanted). It needs
    the cloud's object to be in the catalogue: the prior works on the object's parts."""

    source = "prior"

    def imagine(self, task, cloud, samples: int = 1, seed: int = 0, perceived_side=None, grasp_type=None, refine: bool = True):
        import time

        from handover.imagery.imagine import ImageryInputError, resolve_side, validate_cloud
        from handover.objects import OBJECT_IDS, load_object
        from handover.types import Imagination

        t0 = time.perf_counter()
        validate_cloud(cloud)
        if cloud.object_id not in OBJECT_IDS:
            raise ImageryInputError(f"the prior needs a catalogue object, got {cloud.object_id!r}; valid: {', '.join(OBJECT_IDS)}")
        side, side_source = resolve_side(task, perceived_side)
        gt = ReceivingGraspType(grasp_type) if grasp_type is not None else ReceivingGraspType.POWER
        hand = prior_imagined_hand(load_object(cloud.object_id), side, gt)
        total = time.perf_counter() - t0
        return Imagination(ok=True, task=task, side=side, side_source=side_source, grasp_type=gt,
                           hands=(hand,) * samples, timings_s={"total": total, "per_sample": total / samples})

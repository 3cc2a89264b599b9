"""``HandModel``: the open, MANO-shaped hand layer (torch, differentiable).

Parameters exactly like MANO's: θ (16, 3) axis-angle — the root's global orientation, then
one local rotation per joint in MANO order — or (16, 6) in Zhou et al.'s 6D form;
a translation t (3,) added to everything; shape β (10,). A local rotation is expressed in
the rest-pose (template) axes and applied about the joint's rest position, as in MANO /
SMPL: G_j = G_parent(j) · [R_j | J_j − J_parent(j)]; vertices follow by linear blend
skinning. The root joint (the wrist) sits at the origin of the template for every β, so
t is the wrist's position.

Outputs: ``vertices`` (B, 778, 3), ``joints`` (B, 16, 3) and ``keypoints`` (B, 21, 3) —
the 16 joints followed by the 5 fingertips thumb, index, middle, ring, pinky, as the
smplx MANO layer appends them (``KEYPOINT_NAMES``). A single unbatched pose is treated as
a batch of one (outputs keep the batch dimension).

The model's values are its own (see ``skeleton`` for the rest frame: fingers +x, palm
normal +z), so θ's from MANO datasets do not transfer one-to-one; the *interface* does,
and ``HandModel.from_mano_file`` runs the official MANO model behind the same interface.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import torch

from handover.hand import mesh as hand_mesh
from handover.hand import rotations as rot
from handover.hand import skeleton as sk
from handover.types import Hand, HandFrame, HandPose

KEYPOINT_NAMES: tuple[str, ...] = sk.JOINT_NAMES + tuple(f"{n}_tip" for n in sk.TIP_ORDER)
NUM_KEYPOINTS = 21
WRIST = 0
INDEX_MCP = 1
MIDDLE_MCP = 4
PINKY_MCP = 7
RING_MCP = 10
THUMB_CMC = 13
TIP_KEYPOINTS: dict[str, int] = {n: 16 + i for i, n in enumerate(sk.TIP_ORDER)}  # thumb 16 ... pinky 20
MIDDLE_TIP = TIP_KEYPOINTS["middle"]


@dataclass(frozen=True)
class HandOutput:
    vertices: torch.Tensor  # (B, V, 3) metres
    joints: torch.Tensor  # (B, 16, 3)
    keypoints: torch.Tensor  # (B, 21, 3)


@dataclass(frozen=True)
class LBSData:
    """Everything a MANO-style layer needs, as numpy arrays (float64)."""

    v_template: np.ndarray  # (V, 3)
    shapedirs: np.ndarray  # (V, 3, S)
    j_template: np.ndarray  # (J, 3) joints of the mean shape
    j_shapedirs: np.ndarray  # (J, 3, S) how the joints move with β (= J_regressor · shapedirs)
    weights: np.ndarray  # (V, J)
    parents: tuple[int, ...]
    faces: np.ndarray  # (F, 3)
    fingertip_ids: np.ndarray  # (5,) thumb, index, middle, ring, pinky
    posedirs: np.ndarray | None = None  # (V, 3, 9 (J-1)) MANO pose correctives, or None
    part_ids: np.ndarray | None = None
    palm_center_ids: np.ndarray | None = None


@lru_cache(maxsize=2)
def _open_model_data(side: Hand) -> LBSData:
    """The project's template for one side; the β basis is the central difference of the
    parametric template at ±1 step of each shape parameter."""
    topo = hand_mesh.template_topology()
    v0, j0 = hand_mesh.build_template()
    shapedirs = np.zeros(v0.shape + (sk.NUM_BETAS,))
    j_shapedirs = np.zeros(j0.shape + (sk.NUM_BETAS,))
    for i in range(sk.NUM_BETAS):
        v_plus, j_plus = hand_mesh.build_template(sk.shape_params_step(i, +1.0))
        v_minus, j_minus = hand_mesh.build_template(sk.shape_params_step(i, -1.0))
        shapedirs[..., i] = 0.5 * (v_plus - v_minus)
        j_shapedirs[..., i] = 0.5 * (j_plus - j_minus)
    faces = topo.faces
    if side == Hand.LEFT:
        m = sk.MIRROR_Y
        v0, j0 = v0 @ m, j0 @ m
        shapedirs = np.einsum("ij,vjs->vis", m, shapedirs)
        j_shapedirs = np.einsum("ij,vjs->vis", m, j_shapedirs)
        faces = faces[:, ::-1].copy()  # a reflection turns the winding inside out
    return LBSData(
        v_template=v0,
        shapedirs=shapedirs,
        j_template=j0,
        j_shapedirs=j_shapedirs,
        weights=topo.weights,
        parents=sk.PARENTS,
        faces=faces,
        fingertip_ids=topo.fingertip_ids,
        part_ids=topo.part_ids,
        palm_center_ids=topo.palm_center_ids,
    )


def _levels(parents: tuple[int, ...]) -> list[tuple[list[int], list[int]]]:
    """Group non-root joints by depth so FK runs one batched step per tree level."""
    depth = [0] * len(parents)
    for j, p in enumerate(parents):
        if p >= 0:
            if p >= j:
                raise ValueError("parents must list each joint after its parent")
            depth[j] = depth[p] + 1
    levels = []
    for d in range(1, max(depth) + 1):
        ids = [j for j in range(len(parents)) if depth[j] == d]
        levels.append((ids, [parents[j] for j in ids]))
    return levels


class HandModel(torch.nn.Module):
    """A MANO-shaped hand layer for one side. ``HandModel("right")`` is the project's open
    model; ``HandModel.from_mano_file(path)`` wraps the official MANO file."""

    def __init__(self, side: Hand | str = Hand.RIGHT, *, _data: LBSData | None = None):
        super().__init__()
        self.side = Hand(side)
        data = _data if _data is not None else _open_model_data(self.side)
        self._data = data
        f32 = torch.float32
        num_v = len(data.v_template)
        self.register_buffer("v_template", torch.as_tensor(data.v_template, dtype=f32))
        self.register_buffer("shapedirs_flat", torch.as_tensor(data.shapedirs.reshape(num_v * 3, -1).T.copy(), dtype=f32))
        self.register_buffer("j_template", torch.as_tensor(data.j_template, dtype=f32))
        self.register_buffer(
            "j_shapedirs_flat", torch.as_tensor(data.j_shapedirs.reshape(len(data.j_template) * 3, -1).T.copy(), dtype=f32)
        )
        self.register_buffer("lbs_weights", torch.as_tensor(data.weights, dtype=f32))
        if data.posedirs is not None:
            self.register_buffer("posedirs_flat", torch.as_tensor(data.posedirs.reshape(num_v * 3, -1).T.copy(), dtype=f32))
        else:
            self.posedirs_flat = None
        self.register_buffer("fingertip_ids", torch.as_tensor(data.fingertip_ids, dtype=torch.long))
        self.parents: tuple[int, ...] = tuple(int(p) for p in data.parents)
        self._levels = [
            (torch.as_tensor(ids, dtype=torch.long), torch.as_tensor(par, dtype=torch.long))
            for ids, par in _levels(self.parents)
        ]
        self.joint_names: tuple[str, ...] = sk.JOINT_NAMES
        self.keypoint_names: tuple[str, ...] = KEYPOINT_NAMES
        self.faces: np.ndarray = np.asarray(data.faces, dtype=np.int64)
        self.num_betas = data.shapedirs.shape[-1]
        self.part_ids = data.part_ids
        self.part_names = hand_mesh.PART_NAMES if data.part_ids is not None else None
        self.palm_center_ids = data.palm_center_ids
        self._cast_cache: dict = {}

    # --- construction from the official files --------------------------------------------

    @classmethod
    def from_mano_file(cls, path, side: Hand | str | None = None, **kwargs) -> "HandModel":
        """Load ``MANO_RIGHT.pkl`` / ``MANO_LEFT.pkl`` (see ``mano_loader``)."""
        from handover.hand.mano_loader import load_mano_data

        data, file_side = load_mano_data(path, side=side, **kwargs)
        return cls(file_side, _data=data)

    # --- properties -----------------------------------------------------------------------

    @property
    def num_vertices(self) -> int:
        return self.v_template.shape[0]

    @property
    def num_joints(self) -> int:
        return self.j_template.shape[0]

    @property
    def fingertip_vertex_ids(self) -> np.ndarray:
        return self.fingertip_ids.cpu().numpy()

    def _buffers_as(self, dtype: torch.dtype, device: torch.device):
        names = ("v_template", "shapedirs_flat", "j_template", "j_shapedirs_flat", "lbs_weights", "posedirs_flat")
        if dtype == self.v_template.dtype and device == self.v_template.device:
            return tuple(getattr(self, n) for n in names)
        key = (dtype, device)
        if key not in self._cast_cache:
            self._cast_cache[key] = tuple(
                None if getattr(self, n) is None else getattr(self, n).to(dtype=dtype, device=device) for n in names
            )
        return self._cast_cache[key]

    def _apply(self, fn, *args, **kwargs):  # .to()/.double() invalidate the cast cache
        self._cast_cache = {}
        return super()._apply(fn, *args, **kwargs)

    # --- the layer -----------------------------------------------------------------------

    def forward(
        self,
        theta: torch.Tensor,
        translation: torch.Tensor | None = None,
        beta: torch.Tensor | None = None,
        rotation: str = "axis_angle",
        vertex_ids: torch.Tensor | None = None,
    ) -> HandOutput:
        """θ (B, 16, 3) axis-angle or (B, 16, 6) 6D (``rotation="6d"``); t (B, 3); β (B, 10).
        Unbatched inputs are a batch of one; missing t, β are zero. Differentiable in all three.
        ``vertex_ids`` skins only those vertices (``vertices`` is then (B, len(ids), 3));
        joints and keypoints are complete either way."""
        theta = torch.as_tensor(theta)
        if not theta.is_floating_point():
            theta = theta.float()
        if theta.dim() == 2:
            theta = theta[None]
        dtype, device = theta.dtype, theta.device
        batch = theta.shape[0]
        num_j = self.num_joints
        v_t, sdirs, j_t, jdirs, weights, pdirs = self._buffers_as(dtype, device)

        if rotation == "axis_angle":
            if theta.shape[1:] != (num_j, 3):
                raise ValueError(f"axis-angle theta must be (B, {num_j}, 3), got {tuple(theta.shape)}")
            rmats = rot.axis_angle_to_matrix(theta)
        elif rotation == "6d":
            if theta.shape[1:] != (num_j, 6):
                raise ValueError(f"6D theta must be (B, {num_j}, 6), got {tuple(theta.shape)}")
            rmats = rot.rotation_6d_to_matrix(theta)
        else:
            raise ValueError(f"rotation must be 'axis_angle' or '6d', got {rotation!r}")

        if beta is None:
            beta = torch.zeros(batch, self.num_betas, dtype=dtype, device=device)
        else:
            beta = torch.as_tensor(beta, dtype=dtype, device=device)
            if beta.dim() == 1:
                beta = beta[None]
            beta = beta.expand(batch, -1)
        if translation is None:
            translation = torch.zeros(batch, 3, dtype=dtype, device=device)
        else:
            translation = torch.as_tensor(translation, dtype=dtype, device=device)
            if translation.dim() == 1:
                translation = translation[None]
            translation = translation.expand(batch, -1)

        num_v = v_t.shape[0]
        v_shaped = v_t + (beta @ sdirs).view(batch, num_v, 3)
        joints_rest = j_t + (beta @ jdirs).view(batch, num_j, 3)
        if pdirs is not None:
            eye = torch.eye(3, dtype=dtype, device=device)
            pose_feature = (rmats[:, 1:] - eye).reshape(batch, -1)
            v_shaped = v_shaped + (pose_feature @ pdirs).view(batch, num_v, 3)

        # Forward kinematics, one tree level at a time.
        rel = joints_rest.clone()
        rel[:, 1:] = joints_rest[:, 1:] - joints_rest[:, list(self.parents[1:])]
        glob_r = torch.empty(batch, num_j, 3, 3, dtype=dtype, device=device)
        glob_t = torch.empty(batch, num_j, 3, dtype=dtype, device=device)
        glob_r[:, 0] = rmats[:, 0]
        glob_t[:, 0] = joints_rest[:, 0]
        for ids, par in self._levels:
            parent_r = glob_r[:, par]
            glob_r[:, ids] = parent_r @ rmats[:, ids]
            glob_t[:, ids] = (parent_r @ rel[:, ids, :, None]).squeeze(-1) + glob_t[:, par]

        # LBS: A_j = [G_R | G_t − G_R J_j] maps rest positions to posed ones.
        if vertex_ids is None:
            skin_ids = None
        else:
            skin_ids = torch.cat((torch.as_tensor(vertex_ids, dtype=torch.long, device=device), self.fingertip_ids))
            v_shaped, weights, num_v = v_shaped[:, skin_ids], weights[skin_ids], len(skin_ids)
        a_t = glob_t - (glob_r @ joints_rest[..., None]).squeeze(-1)
        a = torch.cat((glob_r, a_t[..., None]), dim=-1).reshape(batch, num_j, 12)
        per_vertex = (weights @ a).view(batch, num_v, 3, 4)
        vertices = (per_vertex[..., :3] @ v_shaped[..., None]).squeeze(-1) + per_vertex[..., 3]
        vertices = vertices + translation[:, None]
        joints = glob_t + translation[:, None]
        if skin_ids is None:
            keypoints = torch.cat((joints, vertices[:, self.fingertip_ids]), dim=1)
        else:
            keypoints = torch.cat((joints, vertices[:, -5:]), dim=1)
            vertices = vertices[:, :-5]
        return HandOutput(vertices=vertices, joints=joints, keypoints=keypoints)

    # --- numpy helpers ---------------------------------------------------------------------

    def pose_hand(self, pose: HandPose) -> tuple[np.ndarray, np.ndarray]:
        """Vertices (V, 3) and keypoints (21, 3) of a HandPose, float64 numpy."""
        if Hand(pose.side) != self.side:
            raise ValueError(f"HandPose is for the {Hand(pose.side).value} hand, this model is the {self.side.value}")
        with torch.no_grad():
            out = self.forward(
                torch.as_tensor(np.asarray(pose.theta_rad, dtype=np.float64)),
                torch.as_tensor(np.asarray(pose.translation_m, dtype=np.float64)),
                torch.as_tensor(np.asarray(pose.beta, dtype=np.float64)),
            )
        return out.vertices[0].numpy(), out.keypoints[0].numpy()

    def hand_frame(self, vertices, keypoints) -> HandFrame:
        """The paper's hand frame of posed vertices/keypoints of this side."""
        from handover.hand.frame import compute_hand_frame

        return compute_hand_frame(vertices, keypoints, self.side)


@lru_cache(maxsize=2)
def get_hand_model(side: Hand | str) -> HandModel:
    """A shared open model per side (building one takes ~50 ms)."""
    return HandModel(Hand(side))


def pose_hand(pose: HandPose) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and keypoints of a HandPose with the shared open model of its side."""
    return get_hand_model(Hand(pose.side)).pose_hand(pose)


def mirror_axis_angle(theta) -> np.ndarray | torch.Tensor:
    """Right-hand θ → the mirrored left-hand θ (and back): ω ↦ (−ωx, ωy, −ωz)."""
    if isinstance(theta, torch.Tensor):
        return theta * torch.as_tensor(sk.AXIS_ANGLE_MIRROR, dtype=theta.dtype, device=theta.device)
    return np.asarray(theta) * sk.AXIS_ANGLE_MIRROR


def mirror_points(points) -> np.ndarray | torch.Tensor:
    """Reflect positions through the x–z plane (y → −y)."""
    if isinstance(points, torch.Tensor):
        return points * torch.as_tensor([1.0, -1.0, 1.0], dtype=points.dtype, device=points.device)
    return np.asarray(points) * np.array([1.0, -1.0, 1.0])

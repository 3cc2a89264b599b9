"""The imagery networks (torch): a PointNet object encoder, the contact-map CVAE and the
transformer denoiser over the hand's {t, θ 16×6D}, after Text2HOI (Cha et al., CVPR 2024),
sized to train on two CPU cores.

Tensors: an object cloud is (B, N, 6) — positions relative to the cloud's centroid in
decimetres (so a hand-sized object spans about ±1) and outward normals. A hand is
(B, 17, 6): 16 rows of 6D joint rotations (root first, MANO order) and a last row holding
the wrist translation relative to the centroid in decimetres (padded with zeros).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
import torch
from torch import nn

from handover.hand import rotations as rot

HAND_TOKENS = 17
TOKEN_DIM = 6
TEXT_DIM = 384  # all-MiniLM-L6-v2
NUM_SIDES = 2
NUM_GRASP_TYPES = 3
POSITION_SCALE = 10.0  # metres → decimetres


def object_cloud_tensor(points_O_m: np.ndarray, normals_O: np.ndarray) -> tuple[torch.Tensor, np.ndarray]:
    """A cloud as the networks see it: (N, 6) centred decimetres and normals; and the centroid."""
    centroid = points_O_m.mean(axis=0)
    x = np.concatenate(((points_O_m - centroid) * POSITION_SCALE, normals_O), axis=1)
    return torch.as_tensor(x, dtype=torch.float32), centroid


def hand_to_tokens(theta: np.ndarray, translation: np.ndarray, centroid: np.ndarray) -> torch.Tensor:
    """(…, 16, 3) θ and (…, 3) t in O → (…, 17, 6) tokens relative to the cloud's centroid."""
    th = torch.as_tensor(theta, dtype=torch.float32)
    six = rot.axis_angle_to_rotation_6d(th)
    t = torch.as_tensor((translation - centroid) * POSITION_SCALE, dtype=torch.float32)
    row = torch.cat((t, torch.zeros_like(t)), -1)
    return torch.cat((six, row[..., None, :]), -2)


def tokens_to_hand(tokens: torch.Tensor, centroid: torch.Tensor):
    """(B, 17, 6) → (B, 16, 6) 6D θ and (B, 3) translation in metres in O."""
    return tokens[:, :16], tokens[:, 16, :3] / POSITION_SCALE + centroid


@dataclass(frozen=True)
class NetworkConfig:
    width: int = 128
    point_feature: int = 128
    layers: int = 3
    heads: int = 4
    ff: int = 256
    object_tokens: int = 24
    latent: int = 16
    dropout: float = 0.0

    def as_dict(self) -> dict:
        return asdict(self)


class PointNet(nn.Module):
    """Shared per-point MLP and a max-pooled global feature (Qi et al., CVPR 2017). The
    segmentation head (a point's local feature with the global one) runs only on the
    points asked for, which keeps training affordable on a CPU."""

    def __init__(self, in_dim: int, width: int, out_dim: int):
        super().__init__()
        self.local = nn.Sequential(nn.Linear(in_dim, 64), nn.ReLU(), nn.Linear(64, width), nn.ReLU())
        self.glob = nn.Sequential(nn.Linear(width, width), nn.ReLU(), nn.Linear(width, out_dim))
        self.point = nn.Sequential(nn.Linear(width + out_dim, width), nn.ReLU(), nn.Linear(width, out_dim))

    def forward(self, x: torch.Tensor):
        """(B, N, in) → local (B, N, width), global (B, out)."""
        h = self.local(x)
        return h, self.glob(h.max(dim=1).values)

    def point_features(self, h: torch.Tensor, g: torch.Tensor) -> torch.Tensor:
        return self.point(torch.cat((h, g[:, None].expand(-1, h.shape[1], -1)), dim=-1))


def _condition(text: torch.Tensor, side: torch.Tensor, grasp: torch.Tensor, text_proj, side_emb, grasp_emb):
    return text_proj(text) + side_emb(side) + grasp_emb(grasp)


class ContactCVAE(nn.Module):
    """Per-point contact probability on the object, conditioned on the text, side and
    receiving type; the latent carries which of the many possible contacts to imagine.
    The encoder sees the contact through the contact-weighted mean and max of the points'
    features."""

    def __init__(self, cfg: NetworkConfig = NetworkConfig()):
        super().__init__()
        w, f, z = cfg.width, cfg.point_feature, cfg.latent
        self.cfg = cfg
        self.points = PointNet(6, w, f)
        self.text_proj = nn.Linear(TEXT_DIM, f)
        self.side_emb = nn.Embedding(NUM_SIDES, f)
        self.grasp_emb = nn.Embedding(NUM_GRASP_TYPES, f)
        self.to_latent = nn.Sequential(nn.Linear(2 * w + 2 * f, w), nn.ReLU(), nn.Linear(w, 2 * z))
        self.cond_proj = nn.Linear(2 * f + z, w)
        self.local_proj = nn.Linear(w, w)
        self.dec = nn.Sequential(nn.ReLU(), nn.Linear(w, 64), nn.ReLU(), nn.Linear(64, 1))

    def _features(self, cloud, text, side, grasp):
        h, g = self.points(cloud)
        c = _condition(text, side, grasp, self.text_proj, self.side_emb, self.grasp_emb)
        return h, g, c

    def _decode(self, h, g, c, z):
        return self.dec(self.local_proj(h) + self.cond_proj(torch.cat((g, c, z), -1))[:, None]).squeeze(-1)

    def forward(self, cloud, text, side, grasp, contact):
        """Training pass: (logits (B, N), mu, logvar)."""
        h, g, c = self._features(cloud, text, side, grasp)
        wgt = contact[..., None]
        mean_c = (h * wgt).sum(1) / wgt.sum(1).clamp(min=1.0)
        max_c = (h * wgt).max(dim=1).values
        mu, logvar = self.to_latent(torch.cat((mean_c, max_c, g, c), -1)).chunk(2, -1)
        z = mu + torch.randn_like(mu) * (0.5 * logvar).exp()
        return self._decode(h, g, c, z), mu, logvar

    @torch.no_grad()
    def sample(self, cloud, text, side, grasp, generator: torch.Generator | None = None):
        h, g, c = self._features(cloud, text, side, grasp)
        z = torch.randn(cloud.shape[0], self.cfg.latent, generator=generator)
        return torch.sigmoid(self._decode(h, g, c, z))


def timestep_embedding(t: torch.Tensor, dim: int) -> torch.Tensor:
    half = dim // 2
    freqs = torch.exp(-math.log(10000.0) * torch.arange(half, dtype=torch.float32) / half)
    a = t.float()[:, None] * freqs[None]
    return torch.cat((a.sin(), a.cos()), -1)


class HandDenoiser(nn.Module):
    """Transformer encoder over the 17 noisy hand tokens plus condition tokens (time, text,
    side, receiving type, the object's global feature and a subset of its points with
    their contact probability); predicts the clean hand x₀."""

    def __init__(self, cfg: NetworkConfig = NetworkConfig()):
        super().__init__()
        d, f = cfg.width, cfg.point_feature
        self.cfg = cfg
        self.points = PointNet(6, cfg.width, f)
        self.hand_in = nn.Linear(TOKEN_DIM, d)
        self.hand_pos = nn.Parameter(torch.zeros(HAND_TOKENS, d))
        self.time = nn.Sequential(nn.Linear(d, d), nn.GELU(), nn.Linear(d, d))
        self.text_proj = nn.Linear(TEXT_DIM, d)
        self.side_emb = nn.Embedding(NUM_SIDES, d)
        self.grasp_emb = nn.Embedding(NUM_GRASP_TYPES, d)
        self.global_proj = nn.Linear(f, d)
        self.point_proj = nn.Linear(f + 1 + 3, d)  # feature, contact, position
        self.kind = nn.Parameter(torch.zeros(6, d))  # token-type embeddings
        layer = nn.TransformerEncoderLayer(d, cfg.heads, cfg.ff, cfg.dropout, activation="gelu", batch_first=True, norm_first=True)
        self.transformer = nn.TransformerEncoder(layer, cfg.layers, enable_nested_tensor=False)
        self.out = nn.Sequential(nn.LayerNorm(d), nn.Linear(d, TOKEN_DIM))
        nn.init.normal_(self.hand_pos, std=0.02)
        nn.init.normal_(self.kind, std=0.02)

    def encode_object(self, cloud: torch.Tensor, contact: torch.Tensor, point_index: torch.Tensor):
        """Condition tokens of the object: (B, 1 + object_tokens, d)."""
        h, g = self.points(cloud)
        b = torch.arange(cloud.shape[0])[:, None]
        p = self.points.point_features(h[b, point_index], g)
        sel = torch.cat((p, contact[b, point_index][..., None], cloud[b, point_index, :3]), -1)
        return torch.cat((self.global_proj(g)[:, None] + self.kind[4], self.point_proj(sel) + self.kind[5]), 1)

    def forward(self, x_t, t, text, side, grasp, object_tokens):
        d = self.cfg.width
        h = self.hand_in(x_t) + self.hand_pos
        cond = torch.stack(
            (
                self.time(timestep_embedding(t, d)) + self.kind[0],
                self.text_proj(text) + self.kind[1],
                self.side_emb(side) + self.kind[2],
                self.grasp_emb(grasp) + self.kind[3],
            ),
            1,
        )
        z = self.transformer(torch.cat((h, cond, object_tokens), 1))
        return self.out(z[:, :HAND_TOKENS])

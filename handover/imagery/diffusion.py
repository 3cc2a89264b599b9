"""The noise schedule and samplers, apart from the network (as diffusion_policy keeps them):
DDPM forward noising with the cosine schedule (Nichol & Dhariwal 2021), a network that
predicts the clean sample x₀ (as MDM and Text2HOI do), and the deterministic DDIM sampler
(Song et al. 2021) over a few evenly spaced steps."""

from __future__ import annotations

import math

import torch


class NoiseSchedule:
    def __init__(self, steps: int = 100):
        self.steps = steps
        s = 0.008
        x = torch.linspace(0, steps, steps + 1, dtype=torch.float64)
        f = torch.cos(((x / steps) + s) / (1 + s) * math.pi / 2) ** 2
        alpha_bar = f / f[0]
        betas = (1 - alpha_bar[1:] / alpha_bar[:-1]).clamp(max=0.999)
        self.alpha_bar = torch.cumprod(1 - betas, 0).float()  # ᾱ_t for t = 0 … steps−1

    def add_noise(self, x0: torch.Tensor, t: torch.Tensor, noise: torch.Tensor) -> torch.Tensor:
        a = self.alpha_bar[t].view(-1, *([1] * (x0.dim() - 1)))
        return a.sqrt() * x0 + (1 - a).sqrt() * noise

    def ddim_timesteps(self, num_steps: int) -> list[int]:
        if not 1 <= num_steps <= self.steps:
            raise ValueError(f"sampling steps must be in [1, {self.steps}], got {num_steps}")
        return [int(round(v)) for v in torch.linspace(self.steps - 1, 0, num_steps).tolist()]

    @torch.no_grad()
    def ddim_sample(self, predict_x0, shape, num_steps: int = 10, generator: torch.Generator | None = None):
        """``predict_x0(x_t, t_batch) -> x̂₀``; returns x₀ after ``num_steps`` DDIM steps (η = 0)."""
        x = torch.randn(shape, generator=generator)
        ts = self.ddim_timesteps(num_steps)
        x0 = x
        for i, t in enumerate(ts):
            tb = torch.full((shape[0],), t, dtype=torch.long)
            x0 = predict_x0(x, tb)
            if i == len(ts) - 1:
                break
            a_t, a_next = self.alpha_bar[t], self.alpha_bar[ts[i + 1]]
            eps = (x - a_t.sqrt() * x0) / (1 - a_t).sqrt()
            x = a_next.sqrt() * x0 + (1 - a_next).sqrt() * eps
        return x0

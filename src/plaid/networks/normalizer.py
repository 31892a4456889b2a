"""Running observation statistics and the normalisation they define."""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor, nn


class RunningNorm(nn.Module):
    """Per-dimension running mean and variance of observations; ``forward`` standardises.

    ``update(x)`` merges the statistics of a batch ``x`` ``(n, dim)`` into the running ones with
    the parallel (Chan et al.) form of Welford's algorithm, so feeding the data in any split
    gives the mean and population variance (ddof=0) of all of it. ``forward(x)`` returns
    ``clamp((x - mean) / sqrt(var + eps), -clip, clip)``, computed in ``x``'s dtype.

    A dimension whose variance is at most ``min_var`` (a constant input, such as the terrain
    heights on flat ground) is centred but not scaled, so it maps to ~0 at its constant value
    and to ``x - mean`` elsewhere rather than to +-clip.

    The statistics are float64 buffers ``mean``, ``var`` and ``count`` (all ``(dim,)``; the count
    is per dimension so that input injection can start new dimensions from no data), so they are
    saved in ``state_dict()``. A dimension with count 0 has mean 0 and var 1 (identity). Set
    ``frozen = True`` (or simply do not call ``update``) to keep them fixed; ``forward`` never
    changes them.
    """

    mean: Tensor
    var: Tensor
    count: Tensor

    def __init__(self, dim: int, clip: float = 10.0, eps: float = 1e-8, min_var: float = 1e-8,
                 frozen: bool = False) -> None:
        super().__init__()
        if dim < 1:
            raise ValueError(f"RunningNorm dim must be >= 1, got {dim}")
        if not clip > 0:
            raise ValueError(f"RunningNorm clip must be > 0, got {clip}")
        if not eps >= 0 or not min_var >= 0:
            raise ValueError(f"RunningNorm eps and min_var must be >= 0, got {eps}, {min_var}")
        self.dim = int(dim)
        self.clip = float(clip)
        self.eps = float(eps)
        self.min_var = float(min_var)
        self.frozen = bool(frozen)
        self.register_buffer("mean", torch.zeros(self.dim, dtype=torch.float64))
        self.register_buffer("var", torch.ones(self.dim, dtype=torch.float64))
        self.register_buffer("count", torch.zeros(self.dim, dtype=torch.float64))

    @torch.no_grad()
    def update(self, x: Tensor | np.ndarray) -> None:
        """Merge the batch ``x`` ``(n, dim)`` (or ``(..., dim)``) into the statistics."""
        if self.frozen:
            return
        x = torch.as_tensor(x).to(device=self.mean.device, dtype=torch.float64)
        if x.shape[-1] != self.dim:
            raise ValueError(f"RunningNorm({self.dim}).update got a batch of shape "
                             f"{tuple(x.shape)}")
        x = x.reshape(-1, self.dim)
        n = x.shape[0]
        if n == 0:
            return
        batch_mean = x.mean(0)
        batch_var = x.var(0, unbiased=False)
        count = self.count
        total = count + n
        delta = batch_mean - self.mean
        m2 = self.var * count + batch_var * n + delta.square() * count * n / total
        self.mean.add_(delta * n / total)
        self.var.copy_(m2 / total)
        self.count.copy_(total)

    def scale(self) -> Tensor:
        """``1 / sqrt(var + eps)``, or 1 where ``var <= min_var`` (float64, ``(dim,)``)."""
        inv = torch.rsqrt(self.var + self.eps)
        return torch.where(self.var > self.min_var, inv, torch.ones_like(inv))

    def forward(self, x: Tensor) -> Tensor:
        mean, scale = self._affine(x.dtype)
        return ((x - mean) * scale).clamp(-self.clip, self.clip)

    def _affine(self, dtype: torch.dtype) -> tuple[Tensor, Tensor]:
        """``mean`` and :meth:`scale` in ``dtype``, kept until the statistics change: every
        write to them (``update``, ``load_state_dict``, any in-place edit) bumps their tensors'
        version counters, which key the cache (a policy step's normalisation was a tenth of
        its time)."""
        key = (id(self.mean), self.mean._version, id(self.var), self.var._version, dtype)
        cache = getattr(self, "_cache", None)
        if cache is None or cache[0] != key:
            cache = self._cache = (key, self.mean.to(dtype), self.scale().to(dtype))
        return cache[1], cache[2]

    def spec(self) -> dict:
        """The constructor arguments (the statistics live in ``state_dict()``)."""
        return {"dim": self.dim, "clip": self.clip, "eps": self.eps, "min_var": self.min_var}

    def extra_repr(self) -> str:
        return (f"{self.dim}, clip={self.clip}, eps={self.eps}, min_var={self.min_var}, "
                f"frozen={self.frozen}")

"""Small network builders: MLPs, the convolutional image encoder and decoder, a vectorised ensemble."""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn


def mlp(in_dim: int, hidden_dim: int, out_dim: int, layers: int = 2) -> nn.Sequential:
    """``layers`` hidden layers of Linear + LayerNorm + SiLU, then a linear output."""
    modules: list[nn.Module] = []
    width = in_dim
    for _ in range(layers):
        modules += [nn.Linear(width, hidden_dim), nn.LayerNorm(hidden_dim), nn.SiLU()]
        width = hidden_dim
    modules.append(nn.Linear(width, out_dim))
    return nn.Sequential(*modules)


def image_to_input(frames: torch.Tensor, size: int) -> torch.Tensor:
    """uint8 frames (N, H, W, 3) -> float (N, 3, size, size) in [-0.5, 0.5], channels-last in memory.

    Resizing happens on the uint8 channels-last view (PyTorch's antialiased bilinear fast path): about
    8x cheaper than converting 128x128 frames to float and area-pooling them.
    """
    assert frames.ndim == 4 and frames.shape[-1] == 3, frames.shape
    assert frames.dtype == torch.uint8, frames.dtype
    images = frames.permute(0, 3, 1, 2)
    if images.device.type != "cpu":
        images = images.float()  # the uint8 fast path is CPU-only; GPUs resize floats just as fast
    if images.shape[-1] != size or images.shape[-2] != size:
        images = F.interpolate(images, size=(size, size), mode="bilinear", antialias=True)
    return (images.float() / 255.0 - 0.5).contiguous(memory_format=torch.channels_last)


class ImageEncoder(nn.Module):
    """Strided 4x4 convolutions halving the image down to 4x4, then a linear embedding h_t = enc(x_t)."""

    def __init__(self, obs_size: int, depth: int, embed_dim: int):
        super().__init__()
        stages = int(math.log2(obs_size // 4))
        layers: list[nn.Module] = []
        channels = 3
        for stage in range(stages):
            width = depth * 2**stage
            layers += [nn.Conv2d(channels, width, 4, stride=2, padding=1), nn.SiLU()]
            channels = width
        self.convs = nn.Sequential(*layers)
        self.out = nn.Sequential(nn.Linear(channels * 16, embed_dim), nn.LayerNorm(embed_dim), nn.SiLU())
        self.obs_size = obs_size

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        """images (N, 3, S, S) float -> embeddings (N, E)."""
        assert images.shape[-1] == self.obs_size, (images.shape, self.obs_size)
        return self.out(self.convs(images).flatten(1))


class ImageDecoder(nn.Module):
    """Features -> a 4x4 map -> transposed convolutions up to the reconstruction size (mean image)."""

    def __init__(self, feature_dim: int, size: int, depth: int, out_channels: int = 3):
        super().__init__()
        stages = int(math.log2(size // 4))
        channels = depth * 2 ** (stages - 1)
        self.start = nn.Linear(feature_dim, channels * 16)
        layers: list[nn.Module] = []
        for stage in reversed(range(stages)):
            last = stage == 0
            width = out_channels if last else depth * 2 ** (stage - 1)
            layers.append(nn.ConvTranspose2d(channels, width, 4, stride=2, padding=1))
            if not last:
                layers.append(nn.SiLU())
            channels = width
        self.deconvs = nn.Sequential(*layers)
        self.channels = depth * 2 ** (stages - 1)
        self.size = size

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        """features (N, F) -> images (N, C, size, size)."""
        start = self.start(features).view(-1, self.channels, 4, 4).contiguous(memory_format=torch.channels_last)
        return self.deconvs(start)


class EnsembleLinear(nn.Module):
    """K independent linear layers applied in one batched matmul: (K, N, in) -> (K, N, out)."""

    def __init__(self, members: int, in_dim: int, out_dim: int):
        super().__init__()
        bound = 1.0 / math.sqrt(in_dim)
        self.weight = nn.Parameter(torch.empty(members, in_dim, out_dim).uniform_(-bound, bound))
        self.bias = nn.Parameter(torch.empty(members, 1, out_dim).uniform_(-bound, bound))

    def forward(self, inputs: torch.Tensor) -> torch.Tensor:
        assert inputs.ndim == 3 and inputs.shape[0] == self.weight.shape[0], (inputs.shape, self.weight.shape)
        return torch.baddbmm(self.bias, inputs, self.weight)


class EnsembleMLP(nn.Module):
    """K MLPs with separate weights evaluated together on one shared input (..., in)."""

    def __init__(self, members: int, in_dim: int, hidden_dim: int, out_dim: int, layers: int = 2):
        super().__init__()
        assert layers >= 1, layers
        dims = [in_dim] + [hidden_dim] * layers
        self.hidden = nn.ModuleList(EnsembleLinear(members, a, b) for a, b in zip(dims[:-1], dims[1:], strict=True))
        self.out = EnsembleLinear(members, dims[-1], out_dim)
        self.members = members

    def forward(self, inputs: torch.Tensor) -> torch.Tensor:
        """inputs (..., in), shared by every member -> outputs (K, ..., out)."""
        lead = inputs.shape[:-1]
        first = self.hidden[0]
        members, in_dim, out_dim = first.weight.shape
        # The shared input meets all members' first layers in one GEMM instead of K copies of it.
        weight = first.weight.permute(1, 0, 2).reshape(in_dim, members * out_dim)
        x = inputs.reshape(-1, in_dim) @ weight
        x = F.silu(x.view(-1, members, out_dim).transpose(0, 1) + first.bias)
        for layer in self.hidden[1:]:
            x = F.silu(layer(x))
        out = self.out(x)
        return out.reshape(self.members, *lead, out.shape[-1])

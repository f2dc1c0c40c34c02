"""Small network builders: MLPs, the convolutional image encoder and decoder, a vectorised ensemble, and
the packed copies of the MLPs and the ensemble that the planner's rollouts run on."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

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
    """Strided 4x4 convolutions halving the image down to 4x4, then a linear embedding h_t = enc(x_t).

    ``stem="patch"`` makes the first layer an 8x8 convolution of stride 4 (a quarter of the size in one
    step, every input pixel still seen), followed by the same stride-2 layers from there: at 128² it
    costs about what the 64² encoder does (docs/science.md, wave 2 session 2, section 9)."""

    def __init__(self, obs_size: int, depth: int, embed_dim: int, stem: str = "conv"):
        super().__init__()
        assert stem in ("conv", "patch"), stem
        stages = int(math.log2(obs_size // 4))
        layers: list[nn.Module] = []
        channels = 3
        for stage in range(stages - (stem == "patch")):
            width = depth * 2**stage
            if stage == 0 and stem == "patch":
                layers += [nn.Conv2d(channels, width, 8, stride=4, padding=2), nn.SiLU()]
            else:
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

    def packed(self, dtype: torch.dtype = torch.float32) -> PackedEnsembleMLP:
        """A snapshot of the members' weights for scoring many inputs at once (see ``PackedEnsembleMLP``)."""
        return PackedEnsembleMLP(self, dtype)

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


# Packed copies. CEM scores 512 candidates x 10 steps x 4 iterations per executed action, so its rollouts
# run on snapshots of the weights, in float32 or bfloat16, with every linear layer one GEMM on contiguous
# (N, in) rows. Each packed form computes what its module's forward computes (tests hold them together).

def packed_copy(tensor: torch.Tensor, dtype: torch.dtype) -> torch.Tensor:
    """A contiguous copy in ``dtype``, never a view of the live weights: a packing changes only when re-packed."""
    return tensor.detach().to(dtype, copy=True).contiguous()


@dataclass
class PackedLinear:
    """``nn.Linear`` as x @ weight (+ bias), weight (in, out) contiguous."""

    weight: torch.Tensor
    bias: torch.Tensor | None

    @classmethod
    def of(cls, layer: nn.Linear, dtype: torch.dtype) -> PackedLinear:
        bias = None if layer.bias is None else packed_copy(layer.bias, dtype)
        return cls(packed_copy(layer.weight.t(), dtype), bias)

    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        return x @ self.weight if self.bias is None else torch.addmm(self.bias, x, self.weight)


@dataclass
class PackedLayerNorm:
    """``nn.LayerNorm`` (with its affine weights) over the last axis."""

    weight: torch.Tensor
    bias: torch.Tensor
    eps: float

    @classmethod
    def of(cls, layer: nn.LayerNorm, dtype: torch.dtype) -> PackedLayerNorm:
        assert layer.elementwise_affine and layer.bias is not None, layer
        return cls(packed_copy(layer.weight, dtype), packed_copy(layer.bias, dtype), layer.eps)

    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        return F.layer_norm(x, self.weight.shape, self.weight, self.bias, self.eps)


class PackedMLP:
    """A sequence of Linear, LayerNorm and SiLU layers (``mlp``, the RSSM's input layer and heads) on
    packed weights. Any other layer is refused: a new layer in ``mlp`` needs its packed form here."""

    def __init__(self, layers: nn.Sequential, dtype: torch.dtype) -> None:
        self.layers = [_packed_layer(layer, dtype) for layer in layers]

    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        for layer in self.layers:
            x = layer(x)
        return x


def _packed_layer(layer: nn.Module, dtype: torch.dtype) -> Callable[[torch.Tensor], torch.Tensor]:
    if isinstance(layer, nn.Linear):
        return PackedLinear.of(layer, dtype)
    if isinstance(layer, nn.LayerNorm):
        return PackedLayerNorm.of(layer, dtype)
    if type(layer) is nn.SiLU:
        return F.silu
    raise TypeError(f"no packed form of {type(layer).__name__} (core.models.networks.PackedMLP)")


class PackedEnsembleMLP:
    """An ``EnsembleMLP``'s members on packed weights: the first layers as one (in, K*h) GEMM on the
    shared input, the rest as batched GEMMs; (N, in) -> (K, N, out) in the packing dtype."""

    def __init__(self, members: EnsembleMLP, dtype: torch.dtype) -> None:
        first = members.hidden[0]
        count, in_dim, out_dim = first.weight.shape
        self.count, self.width = count, out_dim
        self.first = PackedLinear(packed_copy(first.weight.permute(1, 0, 2).reshape(in_dim, count * out_dim), dtype),
                                  packed_copy(first.bias.reshape(count * out_dim), dtype))
        self.layers = [(packed_copy(layer.weight, dtype), packed_copy(layer.bias, dtype))
                       for layer in [*members.hidden[1:], members.out]]

    def __call__(self, inputs: torch.Tensor) -> torch.Tensor:
        hidden = F.silu(self.first(inputs)).view(-1, self.count, self.width).transpose(0, 1)
        for index, (weight, bias) in enumerate(self.layers):
            hidden = torch.baddbmm(bias, hidden, weight)
            if index < len(self.layers) - 1:
                hidden = F.silu(hidden)
        return hidden

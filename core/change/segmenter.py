"""The robot segmentation model m_phi: a small U-Net that predicts the robot's pixels in an RGB frame."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn


@dataclass(frozen=True)
class SegmenterConfig:
    """Shape of the network.

    resolution: the working side length; frames of any size are resized to it (area filter) and the
        logits are resized back, so a 128x128 frame costs a 64x64 forward pass.
    channels: channels of the encoder stages; stage k runs at resolution / 2**k.
    """

    resolution: int = 64
    channels: tuple[int, ...] = (12, 24, 32, 48)

    def __post_init__(self) -> None:
        assert self.resolution % 2 ** (len(self.channels) - 1) == 0, (self.resolution, self.channels)


def _block(in_channels: int, out_channels: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(in_channels, out_channels, 3, padding=1, bias=False),
        nn.BatchNorm2d(out_channels),
        nn.ReLU(inplace=True),
        nn.Conv2d(out_channels, out_channels, 3, padding=1, bias=False),
        nn.BatchNorm2d(out_channels),
        nn.ReLU(inplace=True),
    )


class RobotSegmenter(nn.Module):
    """m_phi: frames (N, H, W, 3) uint8 -> robot mask (N, H, W) bool.

    ``forward`` takes a normalised float batch at the working resolution and returns logits;
    ``predict`` and ``features`` take raw uint8 frames of any size. The encoder's feature maps are
    the visual features Psi that the change metric compares.
    """

    def __init__(self, config: SegmenterConfig = SegmenterConfig()) -> None:
        super().__init__()
        self.config = config
        channels = config.channels
        self.encoders = nn.ModuleList(
            [_block(3 if k == 0 else channels[k - 1], channels[k]) for k in range(len(channels))]
        )
        self.upsamplers = nn.ModuleList(
            [nn.ConvTranspose2d(channels[k + 1], channels[k], 2, stride=2) for k in range(len(channels) - 1)]
        )
        self.decoders = nn.ModuleList([_block(2 * channels[k], channels[k]) for k in range(len(channels) - 1)])
        self.head = nn.Conv2d(channels[0], 1, 1)
        # Per-channel statistics of RGB in [0, 1]; buffers so they travel with the checkpoint.
        self.mean: torch.Tensor
        self.std: torch.Tensor
        self.register_buffer("mean", torch.tensor([0.5, 0.5, 0.5]).view(1, 3, 1, 1))
        self.register_buffer("std", torch.tensor([0.25, 0.25, 0.25]).view(1, 3, 1, 1))

    @property
    def device(self) -> torch.device:
        return self.head.weight.device

    def prepare(self, frames: np.ndarray | torch.Tensor) -> torch.Tensor:
        """uint8 (N, H, W, 3) -> normalised float (N, 3, r, r) at the working resolution."""
        frames = torch.as_tensor(frames)
        assert frames.ndim == 4 and frames.shape[-1] == 3 and frames.dtype == torch.uint8, (
            frames.shape,
            frames.dtype,
        )
        batch = frames.to(self.device).permute(0, 3, 1, 2).float().div_(255.0)
        size = self.config.resolution
        if batch.shape[-2:] != (size, size):
            batch = F.interpolate(batch, size=(size, size), mode="area")
        return (batch - self.mean) / self.std

    def encode(self, batch: torch.Tensor) -> list[torch.Tensor]:
        """The encoder's feature maps, finest first: stage k is (N, channels[k], r / 2**k, r / 2**k)."""
        maps = []
        hidden = batch
        for index, encoder in enumerate(self.encoders):
            if index > 0:
                hidden = F.max_pool2d(hidden, 2)
            hidden = encoder(hidden)
            maps.append(hidden)
        return maps

    def decode(self, maps: list[torch.Tensor]) -> torch.Tensor:
        """Encoder feature maps -> robot logits (N, r, r)."""
        hidden = maps[-1]
        for index in reversed(range(len(self.decoders))):
            hidden = self.upsamplers[index](hidden)
            hidden = self.decoders[index](torch.cat([hidden, maps[index]], dim=1))
        return self.head(hidden)[:, 0]

    def forward(self, batch: torch.Tensor) -> torch.Tensor:
        """Normalised (N, 3, r, r) -> robot logits (N, r, r)."""
        return self.decode(self.encode(batch))

    @torch.no_grad()
    def predict_with_features(
        self, frames: np.ndarray | torch.Tensor, batch_size: int = 64
    ) -> tuple[np.ndarray, list[torch.Tensor]]:
        """One forward pass for both outputs: masks (N, H, W) bool at the frames' size and the
        encoder feature maps (Psi), as ``features`` returns them."""
        was_training = self.training
        self.eval()
        frames = torch.as_tensor(frames)
        assert len(frames) > 0, "predict_with_features needs at least one frame"
        height, width = frames.shape[1:3]
        masks, features = [], []
        for start in range(0, len(frames), batch_size):
            batch = self.prepare(frames[start : start + batch_size])
            maps = self.encode(batch)
            logits = self.decode(maps)[:, None]
            if logits.shape[-2:] != (height, width):
                logits = F.interpolate(logits, size=(height, width), mode="bilinear", align_corners=False)
            masks.append((logits[:, 0] > 0).cpu())
            features.append(maps)
        self.train(was_training)
        joined = [torch.cat([chunk[level] for chunk in features]) for level in range(len(self.encoders))]
        return torch.cat(masks).numpy(), joined

    def predict(self, frames: np.ndarray | torch.Tensor) -> np.ndarray:
        """Robot masks (N, H, W) bool at the frames' own size."""
        return self.predict_with_features(frames)[0]

    def features(self, frames: np.ndarray | torch.Tensor) -> list[torch.Tensor]:
        """Psi: the encoder feature maps of the frames, finest first, each (N, C_k, h_k, w_k)."""
        return self.predict_with_features(frames)[1]


def save_segmenter(model: RobotSegmenter, path: Path, metadata: dict[str, Any]) -> None:
    """Write the weights, the network config and ``metadata`` (data seeds, sizes, IoU, command)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    state = {key: value.detach().cpu().half() if value.is_floating_point() else value.cpu()
             for key, value in model.state_dict().items()}
    payload = {"config": asdict(model.config), "state_dict": state, "metadata": metadata}
    temporary = path.with_suffix(path.suffix + ".tmp")
    torch.save(payload, temporary)
    temporary.replace(path)
    path.with_suffix(".json").write_text(json.dumps(metadata, indent=2, sort_keys=True) + "\n")


def read_segmenter(path: Path, device: torch.device | str = "cpu") -> tuple[RobotSegmenter, dict[str, Any]]:
    """Load a checkpoint written by ``save_segmenter``; returns the model (eval mode) and its metadata."""
    payload = torch.load(path, map_location="cpu", weights_only=True)
    config = payload["config"]
    model = RobotSegmenter(SegmenterConfig(resolution=config["resolution"], channels=tuple(config["channels"])))
    model.load_state_dict({key: value.float() if value.is_floating_point() else value
                           for key, value in payload["state_dict"].items()})
    return model.to(device).eval(), payload["metadata"]

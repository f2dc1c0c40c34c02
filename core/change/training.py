"""Training and scoring of the robot segmenter m_phi on (frame, robot mask) pairs."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch
import torch.nn.functional as F

from core.change.segmenter import RobotSegmenter, SegmenterConfig
from core.types import Cancelled, ProgressCallback


@dataclass(frozen=True)
class TrainConfig:
    """Optimisation of m_phi: Adam with a cosine schedule on BCE + soft Dice, flips and brightness jitter."""

    network: SegmenterConfig = field(default_factory=SegmenterConfig)
    epochs: int = 10
    batch_size: int = 32
    learning_rate: float = 3e-3
    weight_decay: float = 1e-5
    dice_weight: float = 1.0
    brightness_jitter: float = 0.15
    seed: int = 0


def mask_iou(predicted: np.ndarray, truth: np.ndarray) -> dict[str, float]:
    """IoU of bool masks (N, H, W): "iou" pools all pixels, "mean_iou" averages per image (an image
    where both masks are empty counts as 1), "trivial_iou" is the all-robot baseline."""
    assert predicted.shape == truth.shape and predicted.ndim == 3, (predicted.shape, truth.shape)
    predicted, truth = predicted.astype(bool), truth.astype(bool)
    intersection = (predicted & truth).sum(axis=(1, 2))
    union = (predicted | truth).sum(axis=(1, 2))
    per_image = np.where(union > 0, intersection / np.maximum(union, 1), 1.0)
    return {
        "iou": float(intersection.sum() / max(union.sum(), 1)),
        "mean_iou": float(per_image.mean()),
        "trivial_iou": float(truth.mean()),
        "images": int(len(truth)),
    }


def _prepare_targets(masks: np.ndarray, resolution: int) -> torch.Tensor:
    """Bool masks (N, H, W) -> float targets (N, r, r) at the working resolution (area averages)."""
    targets = torch.as_tensor(masks).float()[:, None]
    if targets.shape[-1] != resolution:
        targets = F.interpolate(targets, size=(resolution, resolution), mode="area")
    return targets[:, 0]


def _loss(logits: torch.Tensor, targets: torch.Tensor, dice_weight: float) -> torch.Tensor:
    bce = F.binary_cross_entropy_with_logits(logits, targets)
    probabilities = torch.sigmoid(logits)
    intersection = (probabilities * targets).sum(dim=(1, 2))
    dice = 1.0 - (2 * intersection + 1.0) / (probabilities.sum(dim=(1, 2)) + targets.sum(dim=(1, 2)) + 1.0)
    return bce + dice_weight * dice.mean()


def train_segmenter(
    frames: np.ndarray,
    masks: np.ndarray,
    config: TrainConfig = TrainConfig(),
    validation: tuple[np.ndarray, np.ndarray] | None = None,
    device: torch.device | str = "cpu",
    progress: ProgressCallback | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> tuple[RobotSegmenter, list[dict[str, float]]]:
    """Fit m_phi to frames (N, H, W, 3) uint8 and robot masks (N, H, W) bool.

    Returns the model in eval mode and one record per epoch ({"epoch", "loss", and the validation
    figures of ``mask_iou`` when ``validation`` is given}). ``progress`` receives
    {"kind": "segmenter_epoch", "done", "total", "metrics"} after every epoch; ``should_stop``, a
    callable, is polled between batches and raises ``Cancelled`` when it returns True.
    """
    count = len(frames)
    assert frames.shape[0] == masks.shape[0] and frames.shape[1:3] == masks.shape[1:], (frames.shape, masks.shape)
    generator = torch.Generator().manual_seed(config.seed)
    torch.manual_seed(config.seed)
    model = RobotSegmenter(config.network).to(device)
    inputs = torch.cat([model.prepare(frames[start : start + 256]).cpu() for start in range(0, count, 256)])
    targets = _prepare_targets(masks, config.network.resolution)
    optimizer = torch.optim.AdamW(model.parameters(), lr=config.learning_rate, weight_decay=config.weight_decay)
    steps_per_epoch = math.ceil(count / config.batch_size)
    schedule = torch.optim.lr_scheduler.OneCycleLR(
        optimizer, max_lr=config.learning_rate, total_steps=config.epochs * steps_per_epoch, pct_start=0.15
    )
    history: list[dict[str, float]] = []
    for epoch in range(config.epochs):
        model.train()
        order = torch.randperm(count, generator=generator)
        total = 0.0
        for start in range(0, count, config.batch_size):
            if should_stop is not None and should_stop():
                raise Cancelled("segmenter training stopped")
            index = order[start : start + config.batch_size]
            batch, target = inputs[index].to(device), targets[index].to(device)

            # Augment: horizontal flips and a global brightness shift (in normalised units)
            flip = torch.rand(len(index), generator=generator) < 0.5
            batch[flip], target[flip] = batch[flip].flip(-1), target[flip].flip(-1)
            shift = (torch.rand(len(index), 1, 1, 1, generator=generator) * 2 - 1) * config.brightness_jitter
            batch = batch + shift.to(device) / model.std

            loss = _loss(model(batch), target, config.dice_weight)
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
            schedule.step()
            total += loss.item() * len(index)
        record = {"epoch": epoch + 1, "loss": total / count}
        if validation is not None:
            record.update(mask_iou(model.predict(validation[0]), validation[1]))
        history.append(record)
        if progress is not None:
            progress({"kind": "segmenter_epoch", "done": epoch + 1, "total": config.epochs, "metrics": record})
    return model.eval(), history

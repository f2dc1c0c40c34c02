"""The default goal features: a conv encoder trained time-contrastively (R3M-like) on each kitchen's random-play frames."""

from __future__ import annotations

import hashlib
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from core.goals.extractor import ExtractorContext, frames_to_tensor
from core.goals.playdata import PlayDataConfig, collect_play_data
from core.types import Cancelled, ProgressCallback


@dataclass(frozen=True)
class TimeContrastiveConfig:
    """Encoder size and the time-contrastive training schedule.

    The objective follows R3M's time-contrastive term: for frames i < j < k of one trajectory, the
    anchor i must be nearer (negative squared L2 over a temperature) to j than to k and than to the
    positives of the other trajectories in the batch. Both views are augmented independently
    (random shift and colour jitter) so that phi keys on scene content rather than on pixels.
    """

    image_size: int = 64
    channels: tuple[int, ...] = (16, 32, 64, 64)
    embed_dim: int = 64
    steps: int = 400
    batch: int = 32
    learning_rate: float = 3e-4
    positive_window: int = 2
    temperature: float = 0.1
    shift: int = 4
    jitter: float = 0.2
    seed: int = 0


class TimeContrastiveEncoder(nn.Module):
    """phi: (N, H, W, 3) uint8 frames -> (N, embed_dim) unit vectors, trained by ``train_encoder``."""

    name = "tcn"

    def __init__(self, config: TimeContrastiveConfig, device: torch.device | None = None) -> None:
        super().__init__()
        self.config = config
        layers: list[nn.Module] = []
        in_channels = 3
        for channels in config.channels:
            layers += [nn.Conv2d(in_channels, channels, 4, stride=2, padding=1), nn.GroupNorm(8, channels), nn.SiLU()]
            in_channels = channels
        self.conv = nn.Sequential(*layers)
        spatial = config.image_size // 2 ** len(config.channels)
        assert spatial >= 1, (config.image_size, config.channels)
        self.head = nn.Linear(in_channels * spatial * spatial, config.embed_dim)
        self.to(device or torch.device("cpu"))

    @property
    def device(self) -> torch.device:
        return self.head.weight.device

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        """(N, 3, S, S) float images in [0, 1] -> (N, D) unit vectors."""
        size = self.config.image_size
        assert images.ndim == 4 and images.shape[1:] == (3, size, size), images.shape
        return F.normalize(self.head(self.conv(images - 0.5).flatten(1)), dim=-1)

    def fit(self, trajectories: Sequence[np.ndarray]) -> None:
        """Train on the given trajectories' frames (see ``train_encoder``)."""
        train_encoder(self, trajectories)

    @torch.no_grad()
    def embed(self, frames: np.ndarray, batch: int = 256) -> np.ndarray:
        was_training = self.training
        self.eval()
        parts = [
            self(frames_to_tensor(frames[start : start + batch], self.config.image_size, self.device)).cpu()
            for start in range(0, len(frames), batch)
        ]
        self.train(was_training)
        return torch.cat(parts).numpy().astype(np.float32)


def augment(images: torch.Tensor, shift: int, jitter: float, generator: torch.Generator) -> torch.Tensor:
    """Random shift (replicate-pad, random crop back) and per-image brightness/contrast jitter."""
    count, _, height, width = images.shape
    padded = F.pad(images, (shift, shift, shift, shift), mode="replicate")
    offsets = torch.randint(0, 2 * shift + 1, (count, 2), generator=generator).tolist()
    shifted = torch.stack([padded[n, :, dy : dy + height, dx : dx + width] for n, (dy, dx) in enumerate(offsets)])
    brightness = 1.0 + jitter * (2 * torch.rand(count, 1, 1, 1, generator=generator) - 1)
    contrast = 1.0 + jitter * (2 * torch.rand(count, 1, 1, 1, generator=generator) - 1)
    mean = shifted.mean(dim=(1, 2, 3), keepdim=True)
    return ((shifted - mean) * contrast.to(images) + mean * brightness.to(images)).clamp(0.0, 1.0)


def sample_triplets(lengths: np.ndarray, batch: int, window: int, rng: np.random.Generator) -> np.ndarray:
    """(batch, 4) rows (trajectory, anchor i, positive j, negative k) with 0 < |j - i| <= window and
    |k - i| > |j - i|; k = -1 where the trajectory is too short to have a farther frame."""
    assert (lengths >= 2).all(), lengths
    trajectories = rng.choice(len(lengths), size=batch, replace=len(lengths) < batch)
    rows = np.empty((batch, 4), dtype=np.int64)
    for row, trajectory in enumerate(trajectories):
        frames = int(lengths[trajectory])
        anchor = int(rng.integers(0, frames))
        candidates = [t for t in range(frames) if 0 < abs(t - anchor) <= window]
        positive = int(rng.choice(candidates))
        farther = [t for t in range(frames) if abs(t - anchor) > abs(positive - anchor)]
        negative = int(rng.choice(farther)) if farther else -1
        rows[row] = (trajectory, anchor, positive, negative)
    return rows


def time_contrastive_loss(
    anchor: torch.Tensor, positive: torch.Tensor, negative: torch.Tensor, valid: torch.Tensor, temperature: float
) -> torch.Tensor:
    """InfoNCE with similarity -||a - b||^2 / temperature; the candidates of anchor b are its own positive
    (the target), its own trajectory's farther frame (when ``valid``) and every other positive and negative."""
    batch = anchor.shape[0]
    assert anchor.shape == positive.shape == negative.shape, (anchor.shape, positive.shape, negative.shape)
    candidates = torch.cat([positive, negative])
    logits = -torch.cdist(anchor, candidates).pow(2) / temperature
    mask = torch.cat([torch.ones(batch, batch, dtype=torch.bool), valid[None, :].expand(batch, batch)], dim=1)
    logits = logits.masked_fill(~mask.to(logits.device), float("-inf"))
    return F.cross_entropy(logits, torch.arange(batch, device=logits.device))


def triplet_accuracy(encoder: TimeContrastiveEncoder, images: torch.Tensor, offsets: np.ndarray, lengths: np.ndarray,
                     rng: np.random.Generator, count: int = 256) -> float:
    """Fraction of (i, j, k) triplets, unaugmented, where phi puts the nearer-in-time frame j nearer to i."""
    rows = sample_triplets(lengths, count, encoder.config.positive_window, rng)
    rows = rows[rows[:, 3] >= 0]
    if len(rows) == 0:
        return float("nan")
    with torch.no_grad():
        base = offsets[rows[:, 0]]
        z = [encoder(images[torch.as_tensor(base + rows[:, c])].float() / 255.0) for c in (1, 2, 3)]
    near, far = (z[0] - z[1]).norm(dim=1), (z[0] - z[2]).norm(dim=1)
    return float((near < far).float().mean())


def train_encoder(
    encoder: TimeContrastiveEncoder,
    trajectories: Sequence[np.ndarray],
    progress: ProgressCallback | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> dict[str, Any]:
    """Train ``encoder`` in place on the trajectories' frames; returns the training metadata."""
    config = encoder.config
    lengths = np.array([len(frames) for frames in trajectories], dtype=np.int64)
    assert len(lengths) > 0 and (lengths >= 2).all(), f"need trajectories of >= 2 frames, got lengths {lengths}"
    offsets = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    # Resized once and kept as uint8: the whole run's frames fit comfortably at 64x64.
    images = torch.cat(
        [(frames_to_tensor(frames, config.image_size, torch.device("cpu")) * 255).round().to(torch.uint8)
         for frames in trajectories]
    ).to(encoder.device)
    rng = np.random.default_rng(config.seed)
    generator = torch.Generator().manual_seed(config.seed)
    optimizer = torch.optim.Adam(encoder.parameters(), lr=config.learning_rate)
    accuracy_before = triplet_accuracy(encoder, images, offsets, lengths, np.random.default_rng(config.seed + 1))
    losses: list[float] = []
    started = time.monotonic()
    encoder.train()
    for step in range(config.steps):
        if should_stop is not None and should_stop():
            raise Cancelled("feature training cancelled")
        # Sample triplets
        rows = sample_triplets(lengths, config.batch, config.positive_window, rng)
        base = offsets[rows[:, 0]]
        valid = torch.as_tensor(rows[:, 3] >= 0)
        picks = [base + rows[:, 1], base + rows[:, 2], base + np.where(rows[:, 3] >= 0, rows[:, 3], rows[:, 1])]
        views = [images[torch.as_tensor(index)].float() / 255.0 for index in picks]
        # Augment each view independently, encode
        anchor, positive, negative = (
            encoder(augment(view, config.shift, config.jitter, generator).to(encoder.device)) for view in views
        )
        # Contrast and update
        loss = time_contrastive_loss(anchor, positive, negative, valid, config.temperature)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        losses.append(float(loss.detach()))
        if progress is not None and (step % 25 == 0 or step == config.steps - 1):
            progress({"kind": "features", "done": step + 1, "total": config.steps, "metrics": {"loss/tcn": losses[-1]}})
    encoder.eval()
    window = max(1, min(50, len(losses) // 5))
    return {
        "frames": int(lengths.sum()),
        "trajectories": len(lengths),
        "steps": config.steps,
        "loss_first": float(np.mean(losses[:window])),
        "loss_last": float(np.mean(losses[-window:])),
        "triplet_accuracy_before": accuracy_before,
        "triplet_accuracy": triplet_accuracy(encoder, images, offsets, lengths, np.random.default_rng(config.seed + 1)),
        "seconds": time.monotonic() - started,
    }


def cache_path(data_dir: Path, kitchen: str) -> Path:
    """Where the kitchen's trained encoder lives."""
    return Path(data_dir) / "features" / f"{kitchen}.pt"


def save_encoder(encoder: TimeContrastiveEncoder, path: Path, metadata: dict[str, Any]) -> None:
    """Write weights, config and training metadata atomically."""
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_suffix(".pt.partial")
    torch.save({"config": asdict(encoder.config), "state_dict": encoder.state_dict(), "metadata": metadata}, partial)
    partial.replace(path)


def load_encoder(path: Path, device: torch.device | None = None) -> tuple[TimeContrastiveEncoder, dict[str, Any]]:
    """Read an encoder written by ``save_encoder``; returns it with its metadata."""
    payload = torch.load(path, map_location=device or "cpu", weights_only=True)
    fields = dict(payload["config"])
    fields["channels"] = tuple(fields["channels"])
    encoder = TimeContrastiveEncoder(TimeContrastiveConfig(**fields), device)
    encoder.load_state_dict(payload["state_dict"])
    return encoder.eval(), dict(payload["metadata"])


def provenance(kitchen: str, config: TimeContrastiveConfig, data: PlayDataConfig) -> dict[str, Any]:
    """What a kitchen's cached encoder must have been trained from and with to be reused: the random-play
    dataset's provenance (version, seeds, count, image size, ...) and the encoder's config."""
    return {"data": data.provenance(kitchen), "encoder": asdict(config)}


def initial_encoder(config: TimeContrastiveConfig, device: torch.device | None = None) -> TimeContrastiveEncoder:
    """A fresh encoder whose initial weights are fixed by ``config.seed`` (not by the global torch RNG,
    whose state depends on whatever ran before)."""
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(config.seed)
        return TimeContrastiveEncoder(config, device)


def state_digest(encoder: TimeContrastiveEncoder) -> str:
    """SHA-256 of the encoder's weights (names and bytes, in order): equal digests, equal phi."""
    digest = hashlib.sha256()
    for name, tensor in encoder.state_dict().items():
        digest.update(name.encode())
        digest.update(tensor.detach().cpu().contiguous().numpy().tobytes())
    return digest.hexdigest()


class CachedTimeContrastive:
    """The ``"tcn"`` extractor: phi trained on the kitchen's own random-play dataset (``playdata.py``),
    never on a run's data, and cached per kitchen with its provenance.

    ``fit(trajectories)`` ignores the run's trajectories (they are only searched, by kNN): it loads the
    kitchen's cache when its provenance matches ``provenance(kitchen, config, data)``, and otherwise
    collects the random-play data, trains and rewrites the cache. So whichever method's run reaches
    first, phi is the same.
    """

    name = "tcn"

    def __init__(self, context: ExtractorContext, config: TimeContrastiveConfig | None = None,
                 refit: bool = False, data: PlayDataConfig | None = None) -> None:
        self.context = context
        self.config = config or TimeContrastiveConfig()
        self.data = data or PlayDataConfig()
        self.provenance = provenance(context.kitchen, self.config, self.data)
        self.path = cache_path(context.data_dir, context.kitchen)
        self.encoder: TimeContrastiveEncoder | None = None
        self.metadata: dict[str, Any] = {}
        self.stale: dict[str, Any] | None = None  # a cache found with another provenance (retrained on fit)
        if self.path.exists() and not refit:
            encoder, metadata = load_encoder(self.path, context.device)
            if metadata.get("provenance") == self.provenance:
                self.encoder, self.metadata = encoder, metadata
            else:
                self.stale = metadata.get("provenance", {})

    def fit(self, trajectories: Sequence[np.ndarray]) -> None:
        """Load phi, or train and cache it on the kitchen's random-play data; ``trajectories`` are not used."""
        if self.encoder is not None:
            return
        emit = self.context.progress or (lambda event: None)
        if self.stale is not None:
            emit({"kind": "status", "message": f"retraining phi for {self.context.kitchen}: the cache at "
                                               f"{self.path} was trained from other data or settings"})
        frames = collect_play_data(self.context.kitchen, self.data, self.context.progress, self.context.should_stop)
        encoder = initial_encoder(self.config, self.context.device)
        metadata = train_encoder(encoder, frames, self.context.progress, self.context.should_stop)
        metadata.update(kitchen=self.context.kitchen, provenance=self.provenance, weights_sha256=state_digest(encoder))
        save_encoder(encoder, self.path, metadata)
        self.encoder, self.metadata, self.stale = encoder, metadata, None

    def embed(self, frames: np.ndarray) -> np.ndarray:
        assert self.encoder is not None, f"no cached encoder at {self.path}; call fit() first"
        return self.encoder.embed(frames)

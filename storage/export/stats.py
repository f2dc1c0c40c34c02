"""Feature statistics as lerobot 0.4.4 computes them (``lerobot/datasets/compute_stats.py``), ported to NumPy.

Per episode: min, max, mean, std, count and the quantiles q01, q10, q50, q90, q99 read from a 5000-bin
histogram per dimension; images are sampled (``sample_indices``), reduced per channel and scaled to [0, 1]
with shape (3, 1, 1). The dataset's statistics aggregate the episodes' one at a time, weighted by count.

One deliberate difference: lerobot squares uint8 pixels in uint8, which wraps, so its image ``std`` comes
out near 0; here pixels are squared in float64, so ``std`` is the true one. Every other number follows
lerobot's arithmetic (dtypes included), and tests/export/lerobot_validate.py recomputes them with
lerobot's own functions.
"""

from __future__ import annotations

from typing import Any

import numpy as np

QUANTILES = (0.01, 0.10, 0.50, 0.90, 0.99)
QUANTILE_KEYS = tuple(f"q{int(q * 100):02d}" for q in QUANTILES)
HISTOGRAM_BINS = 5000

Stats = dict[str, np.ndarray]


def sample_indices(length: int) -> list[int]:
    """lerobot's choice of the frames whose pixels enter an episode's image statistics."""
    minimum, maximum, power = 100, 10_000, 0.75
    if length < minimum:
        minimum = length
    samples = max(minimum, min(int(length**power), maximum))
    return np.round(np.linspace(0, length - 1, samples)).astype(int).tolist()


def _quantile(histogram: np.ndarray, edges: np.ndarray, target: float) -> float:
    cumulative = np.cumsum(histogram)
    index = int(np.searchsorted(cumulative, target))
    if index == 0:
        return float(edges[0])
    if index >= len(cumulative):
        return float(edges[-1])
    before = cumulative[index - 1]
    inside = cumulative[index] - before
    if inside == 0:
        return float(edges[index])
    return float(edges[index] + (target - before) / inside * (edges[index + 1] - edges[index]))


def _basic_stats(array: np.ndarray) -> Stats:
    """Fewer than two rows: no histogram; the quantiles are the mean (lerobot's ``_compute_basic_stats``)."""
    mean = np.mean(array, axis=0)
    stats = {"min": np.min(array, axis=0), "max": np.max(array, axis=0), "mean": mean,
             "std": np.std(array, axis=0), "count": np.array([array.shape[0]])}
    return stats | {key: mean.copy() for key in QUANTILE_KEYS}


def _vector_stats(batch: np.ndarray) -> Stats:
    """Statistics over the rows of ``batch`` (rows, dims), one value per dim (lerobot's RunningQuantileStats
    after a single update)."""
    rows, dims = batch.shape
    minimum, maximum = np.min(batch, axis=0), np.max(batch, axis=0)
    mean = np.mean(batch, axis=0)
    variance = np.mean(batch**2, axis=0) - mean**2
    stats = {"min": minimum, "max": maximum, "mean": mean, "std": np.sqrt(np.maximum(0, variance)),
             "count": np.array([rows])}
    histograms, edges = [], []
    for dim in range(dims):
        bins = np.linspace(minimum[dim] - 1e-10, maximum[dim] + 1e-10, HISTOGRAM_BINS + 1)
        histogram = np.zeros(HISTOGRAM_BINS)
        histogram += np.histogram(batch[:, dim].astype(np.uint8) if batch.dtype == bool else batch[:, dim],
                                  bins=bins)[0]
        histograms.append(histogram)
        edges.append(bins)
    for key, q in zip(QUANTILE_KEYS, QUANTILES, strict=True):
        stats[key] = np.array([_quantile(h, e, q * rows) for h, e in zip(histograms, edges, strict=True)])
    return stats


def feature_stats(values: np.ndarray) -> Stats:
    """An episode's statistics of a numeric feature: (N,) gives shape-(1,) values, (N, D) per-dim values and
    (N, A, B) values per last dim, as lerobot's ``get_feature_stats(axis=0)`` reduces them."""
    array = values.reshape(-1, 1) if values.ndim == 1 else values
    if array.shape[0] < 2:
        return _basic_stats(array)
    stats = _vector_stats(array.reshape(-1, array.shape[-1]))
    stats["count"] = np.array([values.shape[0]])
    return stats


def _pixel_stats(counts: np.ndarray) -> Stats:
    """``_vector_stats`` of one channel's uint8 pixels from their value counts: the sums of integers (and
    of their squares) are exact either way, and each value falls in the histogram bin np.histogram puts it."""
    values = np.arange(len(counts), dtype=np.float64)
    present = np.flatnonzero(counts)
    rows = int(counts.sum())
    minimum, maximum = values[present[0]], values[present[-1]]
    mean = float(counts @ values) / rows
    variance = float(counts @ values**2) / rows - mean**2
    edges = np.linspace(minimum - 1e-10, maximum + 1e-10, HISTOGRAM_BINS + 1)
    bins = np.minimum(np.searchsorted(edges, values[present], side="right") - 1, HISTOGRAM_BINS - 1)
    histogram = np.zeros(HISTOGRAM_BINS)
    np.add.at(histogram, bins, counts[present])
    stats = {"min": np.array([minimum]), "max": np.array([maximum]), "mean": np.array([mean]),
             "std": np.array([np.sqrt(max(0.0, variance))])}
    return stats | {key: np.array([_quantile(histogram, edges, q * rows)]) for key, q in zip(QUANTILE_KEYS, QUANTILES, strict=True)}


def image_stats(frames: np.ndarray) -> Stats:
    """An episode's per-channel statistics of (N, H, W, C) uint8 frames, in [0, 1] with shape (C, 1, 1)."""
    assert frames.dtype == np.uint8, frames.dtype
    sampled = frames[sample_indices(len(frames))]
    if max(sampled.shape[1:3]) >= 300:
        step = int(max(sampled.shape[1:3]) / 150)
        sampled = sampled[:, ::step, ::step]
    channels = [_pixel_stats(np.bincount(sampled[..., channel].ravel(), minlength=256))
                for channel in range(sampled.shape[-1])]
    stats = {key: np.concatenate([channel[key] for channel in channels]).reshape(-1, 1, 1) / 255.0
             for key in channels[0]}
    stats["count"] = np.array([len(sampled)])
    return stats


def _aggregate_feature(parts: list[Stats]) -> Stats:
    means = np.stack([part["mean"] for part in parts])
    variances = np.stack([part["std"] ** 2 for part in parts])
    counts = np.stack([part["count"] for part in parts])
    total = counts.sum(axis=0)
    while counts.ndim < means.ndim:
        counts = np.expand_dims(counts, axis=-1)
    mean = (means * counts).sum(axis=0) / total
    variance = ((variances + (means - mean) ** 2) * counts).sum(axis=0) / total
    aggregated = {"min": np.min(np.stack([part["min"] for part in parts]), axis=0),
                  "max": np.max(np.stack([part["max"] for part in parts]), axis=0),
                  "mean": mean, "std": np.sqrt(variance), "count": total}
    for key in QUANTILE_KEYS:
        if all(key in part for part in parts):
            aggregated[key] = (np.stack([part[key] for part in parts]) * counts).sum(axis=0) / total
    return aggregated


def aggregate(running: dict[str, Stats] | None, episode: dict[str, Stats]) -> dict[str, Stats]:
    """The dataset's statistics after one more episode (lerobot's ``aggregate_stats([running, episode])``)."""
    if running is None:
        return episode
    keys = set(running) | set(episode)
    return {key: _aggregate_feature([stats[key] for stats in (running, episode) if key in stats]) for key in keys}


def jsonable(stats: dict[str, Stats]) -> dict[str, dict[str, Any]]:
    """Statistics as stats.json holds them: nested lists of numbers."""
    return {key: {name: value.tolist() for name, value in feature.items()} for key, feature in stats.items()}

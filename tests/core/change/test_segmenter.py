"""The robot segmenter: shapes, learning on synthetic scenes, checkpoint round trip."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from core.change.segmenter import RobotSegmenter, SegmenterConfig, read_segmenter, save_segmenter
from core.change.training import mask_iou
from tests.core.change.conftest import TINY


def test_predict_and_features_shapes(untrained: RobotSegmenter) -> None:
    frames = np.random.default_rng(0).integers(0, 256, (5, 128, 128, 3), dtype=np.uint8)
    masks, features = untrained.predict_with_features(frames, batch_size=2)
    assert masks.shape == (5, 128, 128) and masks.dtype == bool
    assert [tuple(f.shape) for f in features] == [(5, 8, 64, 64), (5, 16, 32, 32), (5, 32, 16, 16)]
    assert np.array_equal(untrained.predict(frames), masks)
    # Batches of 2 against one of 5: the convolutions may pick other kernels per batch size, so equal up to rounding.
    for a, b in zip(untrained.features(frames), features, strict=True):
        torch.testing.assert_close(a, b)


def test_predicts_at_any_frame_size(untrained: RobotSegmenter) -> None:
    frames = np.zeros((2, 96, 96, 3), np.uint8)
    assert untrained.predict(frames).shape == (2, 96, 96)


def test_it_learns_the_robot(tiny_trained, synthetic_split) -> None:
    model, history = tiny_trained
    frames, masks = synthetic_split["val"]
    figures = mask_iou(model.predict(frames), masks)
    assert history[-1]["loss"] < history[0]["loss"]
    assert figures["iou"] > 0.55, figures
    assert figures["iou"] > 5 * figures["trivial_iou"], figures


def test_checkpoint_round_trip(tmp_path, tiny_trained, synthetic_split) -> None:
    model, _ = tiny_trained
    path = tmp_path / "models" / "segmenter.pt"
    save_segmenter(model, path, {"val_iou": 0.5, "seed": 3})
    loaded, metadata = read_segmenter(path)
    assert metadata == {"val_iou": 0.5, "seed": 3}
    assert path.with_suffix(".json").exists()
    assert loaded.config == TINY
    frames = synthetic_split["val"][0]
    agreement = (loaded.predict(frames) == model.predict(frames)).mean()
    assert agreement > 0.995, agreement


def test_mask_iou_figures() -> None:
    truth = np.zeros((2, 4, 4), bool)
    truth[0, :2] = True
    predicted = truth.copy()
    predicted[0, 2] = True
    figures = mask_iou(predicted, truth)
    assert figures["iou"] == 8 / 12
    assert figures["mean_iou"] == (8 / 12 + 1.0) / 2
    assert figures["trivial_iou"] == 8 / 32


def test_config_rejects_indivisible_resolution() -> None:
    with pytest.raises(AssertionError):
        SegmenterConfig(resolution=60, channels=(8, 16, 32, 64))

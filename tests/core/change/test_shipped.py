"""The shipped segmenter checkpoint: its metadata and its IoU re-measured on fresh kitchen renders."""

from __future__ import annotations

from core.change.checkpoints import (
    SHIPPED_CHECKPOINT,
    load_or_train_segmenter,
    load_segmenter,
    model_path,
    split_figures,
)
from core.change.dataset import DatasetConfig, render_split
from core.change.segmenter import read_segmenter
from core.change.training import TrainConfig


def test_metadata_names_command_seeds_and_iou() -> None:
    _, metadata = read_segmenter(SHIPPED_CHECKPOINT)
    assert metadata["command"].startswith("alan segmenter train")
    assert set(metadata["data_seeds"]) == {"train", "val", "test"}
    assert metadata["val_iou"] >= 0.90 and metadata["test"]["iou"] >= 0.90
    assert SHIPPED_CHECKPOINT.stat().st_size < 4 * 2**20


def test_iou_on_fresh_renders() -> None:
    model = read_segmenter(SHIPPED_CHECKPOINT)[0]
    fresh = DatasetConfig(test_configurations=3, test_seed=8123)
    figures = split_figures(model, render_split(fresh, "test"))
    assert figures["images"] == 12
    assert figures["iou"] >= 0.85, figures
    assert min(figures["by_kitchen"].values()) >= 0.8, figures


def test_the_lab_falls_back_to_the_shipped_checkpoint(tmp_path) -> None:
    model = load_or_train_segmenter(tmp_path)
    assert model.config == read_segmenter(SHIPPED_CHECKPOINT)[0].config
    assert not (tmp_path / "models").exists()
    assert load_segmenter(tmp_path).config == model.config


def test_load_or_train_trains_once_on_first_need(tmp_path) -> None:
    events: list[dict] = []
    tiny = DatasetConfig(train_configurations=1, val_configurations=1, test_configurations=1)
    training = TrainConfig(epochs=1)
    model = load_or_train_segmenter(tmp_path, events.append, dataset=tiny, training=training, shipped=None)
    assert {event["kind"] for event in events} == {"segmenter_render", "segmenter_epoch"}
    assert model_path(tmp_path).exists()
    count = len(events)
    again = load_or_train_segmenter(tmp_path, events.append, dataset=tiny, training=training, shipped=None)
    assert len(events) == count
    assert again.config == model.config

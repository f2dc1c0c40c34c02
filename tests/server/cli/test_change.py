"""``alan segmenter train`` and ``alan change eval --json`` end to end, at tiny sizes."""

from __future__ import annotations

import json

from core.change.checkpoints import SHIPPED_CHECKPOINT
from core.change.segmenter import read_segmenter
from server.cli import main


def test_segmenter_train_writes_checkpoint_and_metadata(tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.setenv("ALAN_DATA", str(tmp_path))
    out = tmp_path / "seg.pt"
    code = main(["segmenter", "train", "--train", "2", "--val", "1", "--test", "1", "--epochs", "1",
                 "--threads", "1", "--out", str(out), "--json"])
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["sizes"] == {"train": 8, "val": 4, "test": 4}
    assert summary["path"] == str(out) and 0.0 <= summary["val_iou"] <= 1.0
    _, metadata = read_segmenter(out)
    assert metadata["command"].startswith("alan segmenter train --train 2 --val 1 --test 1 --epochs 1")
    assert metadata["data_seeds"] == {"train": 1000, "val": 2000, "test": 3000}
    assert json.loads(out.with_suffix(".json").read_text())["val_iou"] == summary["val_iou"]
    assert len(list((tmp_path / "cache").glob("segmenter-*.npz"))) == 3


def test_change_eval_prints_one_json_object(tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.setenv("ALAN_DATA", str(tmp_path))
    code = main(["change", "eval", "--json", "--setting", "kitchen2/shelf", "--steps", "8",
                 "--iou-configurations", "1", "--threads", "1"])
    assert code == 0
    result = json.loads(capsys.readouterr().out)
    assert result["segmenter"]["path"] == str(SHIPPED_CHECKPOINT)
    assert result["segmenter"]["held_out"]["images"] == 2
    change = result["change"]
    assert change["episodes"]["expert"] == 1 and change["episodes"]["robot_only"] == 1
    for key in ("first/learned_mask", "first/true_mask", "previous/learned_mask", "previous/true_mask"):
        assert set(change[key]) >= {"precision", "recall", "iou", "robot_only_false_positive_rate", "detection_rate"}
    assert change["first/true_mask"]["detection_rate"] == 1.0
    assert change["first/learned_mask"]["detection_rate"] == 1.0
    assert change["first/learned_mask"]["robot_only_false_positive_rate"] <= 0.02
    assert change["first/learned_mask"]["precision"] >= 0.5
    assert change["ms_per_frame"] > 0
    assert set(result["goals"]) == {"segmenter_iou_at_least_0.90", "robot_only_false_positives_at_most_1pct",
                                    "detection_rate_at_least_90pct"}


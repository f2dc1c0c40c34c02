"""``alan kitchen show`` writes viewable PNGs; ``alan kitchen check --json`` prints one JSON object."""

from __future__ import annotations

import json

import numpy as np
from PIL import Image

from server.cli import main


def test_show_writes_pictures_of_both_cameras(tmp_path, capsys):
    assert main(["kitchen", "show", "--kitchen", "kitchen2", "--out", str(tmp_path), "--size", "60"]) == 0
    listing = json.loads(capsys.readouterr().out)
    assert len(listing["files"]) == 9
    assert np.asarray(Image.open(tmp_path / "kitchen2.png")).shape == (120, 160, 3)
    rgb = np.asarray(Image.open(tmp_path / f"kitchen2_{listing['policy_camera']}_rgb.png"))
    assert rgb.shape == (60, 80, 3) and rgb.std() > 10, "a real picture, not a blank"
    masks = np.asarray(Image.open(tmp_path / "kitchen2_left_masks.png"))
    assert not np.array_equal(masks, np.asarray(Image.open(tmp_path / "kitchen2_left_rgb.png")))


def test_check_json_reports_one_setting(capsys):
    code = main(["kitchen", "check", "--json", "--setting", "kitchen2/pot", "--seeds", "1"])
    out = capsys.readouterr().out
    report = json.loads(out)["settings"]["kitchen2/pot"]
    assert report["check_env_passed"], report["check_env_messages"]
    assert report["expert_success_rate"] == 1.0 and report["prior_error_m"] < 0.03
    assert code == 0 and out.count("\n") == 1

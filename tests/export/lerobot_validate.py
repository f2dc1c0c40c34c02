"""Reads an exported dataset with lerobot 0.4.4's own ``LeRobotDataset`` and checks it against expected arrays.

Runs in the validator venv (``make lerobot-venv``), not the lab's:

    HF_HUB_OFFLINE=1 .venv-lerobot/bin/python tests/export/lerobot_validate.py ROOT EXPECTED.npz

EXPECTED.npz holds ``feature/<key>`` (every frame of every episode, concatenated, as the store holds it),
``lengths`` (frames per episode), ``tasks`` (the task string per episode), ``episode_metadata`` (a JSON
list: the extra columns each episode's row must hold) and ``video_psnr`` (the lowest PSNR in dB a decoded
video frame may have; video features are lossy, everything else must be equal). Every frame is read through
``dataset[i]``; the statistics are recomputed with lerobot's functions. Prints one JSON object; exits
non-zero (an AssertionError) at the first difference.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import numpy as np


def psnr(decoded: np.ndarray, expected: np.ndarray) -> float:
    error = np.mean((decoded.astype(np.float64) - expected.astype(np.float64)) ** 2)
    return float("inf") if error == 0 else float(10 * np.log10(255.0**2 / error))


def expected_stats(expected: dict[str, np.ndarray], dataset, lengths: np.ndarray) -> list[dict]:
    """Per episode, lerobot's own ``compute_episode_stats`` over the expected arrays; images reduced with
    ``get_feature_stats`` in float64 (lerobot squares uint8 pixels in uint8, which wraps)."""
    from lerobot.datasets.compute_stats import compute_episode_stats, get_feature_stats, sample_indices

    features = dataset.meta.features
    visual = [key for key, feature in features.items() if feature["dtype"] in ("image", "video")]
    starts = np.concatenate([[0], np.cumsum(lengths)])
    episodes = []
    for episode, (start, stop) in enumerate(zip(starts[:-1], starts[1:], strict=True)):
        buffer = {key: expected[f"feature/{key}"][start:stop] for key in features if key not in visual
                  and f"feature/{key}" in expected}
        frame_index = np.arange(stop - start)
        buffer |= {"timestamp": (frame_index / dataset.fps).astype(np.float32), "frame_index": frame_index,
                   "episode_index": np.full(stop - start, episode), "index": np.arange(start, stop),
                   "task_index": np.asarray(dataset.hf_dataset["task_index"][start:stop]).astype(np.int64)}
        stats = compute_episode_stats(buffer, {key: features[key] for key in buffer})
        for key in visual:
            frames = expected[f"feature/{key}"][start:stop]
            sampled = frames[sample_indices(len(frames))].transpose(0, 3, 1, 2).astype(np.float64)
            image = get_feature_stats(sampled, axis=(0, 2, 3), keepdims=True)
            stats[key] = {k: v if k == "count" else np.squeeze(v / 255.0, axis=0) for k, v in image.items()}
        episodes.append(stats)
    return episodes


def close(actual, expected, what: str) -> None:
    actual, expected = np.asarray(actual, dtype=np.float64), np.asarray(expected, dtype=np.float64)
    assert actual.shape == expected.shape, (what, actual.shape, expected.shape)
    assert np.allclose(actual, expected, rtol=1e-9, atol=1e-12), (what, actual, expected)


def main(root: Path, expected_path: Path) -> dict:
    assert os.environ.get("HF_HUB_OFFLINE") == "1", "run offline, so that a missing file fails instead of downloading"
    from lerobot.datasets.compute_stats import aggregate_stats
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    with np.load(expected_path, allow_pickle=False) as archive:
        expected = {key: archive[key] for key in archive.files}
    lengths = expected["lengths"]
    dataset = LeRobotDataset("alan-lab/export", root=root)
    info = dataset.meta.info
    assert info["codebase_version"] == "v3.0", info["codebase_version"]
    assert dataset.num_episodes == len(lengths), (dataset.num_episodes, len(lengths))
    assert dataset.num_frames == len(dataset) == int(lengths.sum()), (dataset.num_frames, int(lengths.sum()))
    episodes = dataset.meta.episodes
    assert [row["length"] for row in episodes] == lengths.tolist()

    # Every frame, read as a training loop reads it
    keys = [key.removeprefix("feature/") for key in expected if key.startswith("feature/")]
    video_keys, image_keys = dataset.meta.video_keys, dataset.meta.image_keys
    lowest_psnr, largest_error = float("inf"), 0
    starts = np.concatenate([[0], np.cumsum(lengths)])
    for episode, start in enumerate(starts[:-1]):
        for t in range(int(lengths[episode])):
            index = int(start) + t
            item = dataset[index]
            assert int(item["episode_index"]) == episode and int(item["frame_index"]) == t, (index, episode, t)
            assert int(item["index"]) == index, (int(item["index"]), index)
            assert abs(float(item["timestamp"]) - t / dataset.fps) < 1e-6, (float(item["timestamp"]), t)
            assert item["task"] == str(expected["tasks"][episode]), (item["task"], expected["tasks"][episode])
            for key in keys:
                want = expected[f"feature/{key}"][index]
                if key in video_keys or key in image_keys:
                    got = np.round(item[key].numpy().transpose(1, 2, 0) * 255.0).astype(np.uint8)
                    if key in image_keys:
                        assert np.array_equal(got, want), (key, index, np.abs(got.astype(int) - want).max())
                    else:
                        lowest_psnr = min(lowest_psnr, psnr(got, want))
                        largest_error = max(largest_error, int(np.abs(got.astype(int) - want).max()))
                        assert psnr(got, want) >= float(expected["video_psnr"]), (key, index, psnr(got, want))
                else:
                    # torch gives integer arrays as int64, whatever their stored width: compare the values
                    got = item[key].numpy().reshape(want.shape)
                    assert np.array_equal(got, want) and np.array_equal(got.astype(want.dtype), want), (key, index, got, want)

    # The statistics, recomputed by lerobot: per episode (the episodes table) and aggregated (stats.json)
    import pyarrow.parquet as pq

    table = pq.read_table(root / "meta/episodes/chunk-000/file-000.parquet").to_pylist()
    per_episode = expected_stats(expected, dataset, lengths)
    for row, stats in zip(table, per_episode, strict=True):
        for key, feature in stats.items():
            for name, value in feature.items():
                close(row[f"stats/{key}/{name}"], value, f"episode {row['episode_index']} stats/{key}/{name}")
    running = per_episode[0]
    for stats in per_episode[1:]:
        running = aggregate_stats([running, stats])
    for key, feature in running.items():
        for name, value in feature.items():
            close(dataset.meta.stats[key][name], value, f"stats.json {key}/{name}")

    # The lab's own metadata: the extra episode columns and info.json's "alan" entry
    for row, extras in zip(episodes, json.loads(str(expected["episode_metadata"])), strict=True):
        for column, value in extras.items():
            assert row[column] == value, (row["episode_index"], column, row[column], value)
    return {"episodes": dataset.num_episodes, "frames": dataset.num_frames, "video_keys": video_keys,
            "image_keys": image_keys, "lowest_video_psnr": None if lowest_psnr == float("inf") else lowest_psnr,
            "largest_video_error": largest_error, "alan": sorted(info.get("alan", {}))}


if __name__ == "__main__":
    print(json.dumps(main(Path(sys.argv[1]), Path(sys.argv[2]))))

"""The LeRobotDataset writer on its own: files roll over by size and chunk, and lerobot still reads every frame."""

from __future__ import annotations

import json

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from storage.export.lerobot import Feature, LeRobotWriter
from tests.export.validator import validate, write_expected


def _features(dtype: str, size: int = 64) -> dict[str, Feature]:
    return {"observation.images.cam": Feature(dtype, (size, size, 3), ["height", "width", "channels"]),
            "observation.state": Feature("float32", (4,), ["a", "b", "c", "d"]),
            "action": Feature("float32", (2,), ["x", "y"])}


@pytest.mark.parametrize("dtype", ["image", "video"])
def test_files_roll_over_by_size_and_chunk_and_lerobot_reads_them_in_order(tmp_path, dtype):
    """Noise frames (incompressible; AV1 squeezes them, so larger for video) into 1 MB files, 2 files a chunk:
    episodes spread over several files and chunks, video timestamps restart in each file, and every frame
    still comes back in order (noise through AV1 only roughly: the layout is what this checks)."""
    rng = np.random.default_rng(5)
    size = 192 if dtype == "video" else 64
    writer = LeRobotWriter(tmp_path / "dataset", 10, _features(dtype, size), chunks_size=2, data_files_size_in_mb=1,
                           video_files_size_in_mb=1, episode_columns={"lab/episode": pa.int64()})
    expected = {key: [] for key in _features(dtype)}
    tasks, metadata = [], []
    for episode in range(10):
        length = 20 + episode
        values = {"observation.images.cam": rng.integers(0, 256, (length, size, size, 3), dtype=np.uint8),
                  "observation.state": rng.normal(size=(length, 4)).astype(np.float32),
                  "action": rng.uniform(-1, 1, (length, 2)).astype(np.float32)}
        task = ["reach", "push"][episode % 2]
        assert writer.add_episode(values, task, {"lab/episode": 100 + episode}) == episode
        for key, value in values.items():
            expected[key].append(value)
        tasks.append(task)
        metadata.append({"lab/episode": 100 + episode})
    info = writer.close()
    root = tmp_path / "dataset"
    assert (info["total_episodes"], info["total_frames"], info["total_tasks"]) == (10, sum(range(20, 30)), 2)

    rows = pq.read_table(root / "meta/episodes/chunk-000/file-000.parquet").to_pylist()
    prefix = "videos/observation.images.cam" if dtype == "video" else "data"
    files = [(row[f"{prefix}/chunk_index"], row[f"{prefix}/file_index"]) for row in rows]
    assert len(set(files)) >= 3 and max(chunk for chunk, _ in files) >= 1, files
    assert files == sorted(files) and all(file < 2 for _, file in files)
    if dtype == "video":
        starts = [row[f"{prefix}/from_timestamp"] for row in rows]
        first_in_file = [i for i in range(10) if i == 0 or files[i] != files[i - 1]]
        assert all(starts[i] == 0.0 for i in first_in_file) and any(s > 0 for s in starts)
        for path in sorted((root / "videos").rglob("*.mp4")):
            assert path.stat().st_size < 2.5 * 2**20  # the encoder's lookahead lets a file run past the mark
    else:
        for path in sorted((root / "data").rglob("*.parquet")):
            assert path.stat().st_size < 2 * 2**20

    checked = validate(root, write_expected(tmp_path / "expected.npz", expected, tasks, metadata, video_psnr=5.0))
    assert checked["frames"] == info["total_frames"]
    assert json.loads((root / "meta/info.json").read_text())["chunks_size"] == 2


def test_the_writer_refuses_what_lerobot_could_not_read(tmp_path):
    (tmp_path / "used").mkdir()
    (tmp_path / "used" / "file").write_text("x")
    with pytest.raises(FileExistsError):
        LeRobotWriter(tmp_path / "used", 10, _features("image"))
    with pytest.raises(AssertionError, match="may not contain '/'"):
        LeRobotWriter(tmp_path / "a", 10, {"bad/name": Feature("float32", (1,))})
    writer = LeRobotWriter(tmp_path / "b", 10, _features("image"))
    with pytest.raises(AssertionError, match="exactly the features"):
        writer.add_episode({"action": np.zeros((3, 2), np.float32)}, "task")
    frames = np.zeros((3, 64, 64, 3), np.uint8)
    with pytest.raises(AssertionError, match="observation.state"):
        writer.add_episode({"observation.images.cam": frames, "observation.state": np.zeros((3, 5), np.float32),
                            "action": np.zeros((3, 2), np.float32)}, "task")

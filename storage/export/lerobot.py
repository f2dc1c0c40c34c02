"""A LeRobotDataset v3.0 writer: episodes of NumPy arrays in, the files lerobot 0.4.4 reads out.

Written with pyarrow (and PyAV for videos), following lerobot's own writer
(``lerobot/datasets/lerobot_dataset.py``, ``utils.py``), which the lab cannot install beside its torch:

    meta/info.json                           codebase_version "v3.0", fps, features, path templates, totals
    meta/stats.json                          per feature min, max, mean, std, count, q01 ... q99
    meta/tasks.parquet                       task strings (the pandas index) -> task_index
    meta/episodes/chunk-000/file-000.parquet one row per episode: tasks, length, dataset_from/to_index,
                                             data/ and videos/ chunk, file and timestamps, stats/..., extras
    data/chunk-CCC/file-FFF.parquet          one row per frame, many episodes per file (a row group each)
    videos/<key>/chunk-CCC/file-FFF.mp4      video features, many episodes per file

Files roll over when the next episode would take them past ``data_files_size_in_mb`` /
``video_files_size_in_mb`` (judged from the bytes written so far, so a video file, whose encoder holds a few
frames back, can run somewhat past it), ``chunks_size`` files per chunk.
"""

from __future__ import annotations

import io
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from PIL import Image

from storage.export import stats as statistics
from storage.export.video import VideoFile, video_info

CODEBASE_VERSION = "v3.0"
CHUNK_FILE = "chunk-{chunk_index:03d}/file-{file_index:03d}"
DATA_PATH = "data/" + CHUNK_FILE + ".parquet"
VIDEO_PATH = "videos/{video_key}/" + CHUNK_FILE + ".mp4"
EPISODES_PATH = "meta/episodes/" + CHUNK_FILE + ".parquet"
TASKS_PATH = "meta/tasks.parquet"


@dataclass(frozen=True)
class Feature:
    """One feature of info.json: ``dtype`` a NumPy dtype name, "image" or "video"; ``shape`` per frame."""

    dtype: str
    shape: tuple[int, ...]
    names: list[str] | None = None

    @property
    def visual(self) -> bool:
        return self.dtype in ("image", "video")

    def info(self) -> dict[str, Any]:
        return {"dtype": self.dtype, "shape": list(self.shape), "names": self.names}

    def arrow_field(self, key: str) -> pa.Field:
        """The column as lerobot's ``datasets`` features store it (Image, Value, List of a fixed length, Array2D)."""
        if self.dtype == "image":
            return pa.field(key, pa.struct([("bytes", pa.binary()), ("path", pa.string())]))
        value = pa.from_numpy_dtype(np.dtype(self.dtype))
        if self.shape == (1,):
            return pa.field(key, value)
        if len(self.shape) == 1:
            return pa.field(key, pa.list_(pa.field("element", value), self.shape[0]))
        assert len(self.shape) == 2, f"{key}: shapes of up to two dimensions are written, got {self.shape}"
        storage = pa.list_(pa.field("element", pa.list_(pa.field("element", value))))
        extension = {"ARROW:extension:metadata": json.dumps([list(self.shape), self.dtype]),
                     "ARROW:extension:name": "datasets.features.features.Array2DExtensionType"}
        return pa.field(key, storage, metadata=extension)

    def hf_feature(self) -> dict[str, Any]:
        """The feature in the ``huggingface`` schema metadata that ``datasets`` 4 writes."""
        if self.dtype == "image":
            return {"_type": "Image"}
        if self.shape == (1,):
            return {"dtype": self.dtype, "_type": "Value"}
        if len(self.shape) == 1:
            return {"feature": {"dtype": self.dtype, "_type": "Value"}, "length": self.shape[0], "_type": "List"}
        return {"shape": list(self.shape), "dtype": self.dtype, "_type": "Array2D"}


DEFAULT_FEATURES = {
    "timestamp": Feature("float32", (1,)),
    "frame_index": Feature("int64", (1,)),
    "episode_index": Feature("int64", (1,)),
    "index": Feature("int64", (1,)),
    "task_index": Feature("int64", (1,)),
}


def _next_file(chunk: int, file: int, chunks_size: int) -> tuple[int, int]:
    return (chunk + 1, 0) if file == chunks_size - 1 else (chunk, file + 1)


def _column(field: pa.Field, feature: Feature, values: np.ndarray, pngs: Sequence[bytes] | None) -> pa.Array:
    """An (N, *shape) array as the field's arrow column, without a round trip through Python lists; an image
    column takes ``pngs`` as they are when given."""
    if feature.dtype == "image":
        encoded = pngs if pngs is not None else [_png(rgb) for rgb in values]
        return pa.array([{"bytes": png, "path": f"frame-{t:06d}.png"} for t, png in enumerate(encoded)],
                        type=field.type)
    if feature.shape == (1,):
        return pa.array(values, type=field.type)
    flat = pa.array(np.ascontiguousarray(values).reshape(-1))
    if len(feature.shape) == 1:
        return pa.FixedSizeListArray.from_arrays(flat, type=field.type)
    rows, inner = values.shape[0], values.shape[1]
    inner_lists = pa.ListArray.from_arrays(pa.array(np.arange(0, rows * inner + 1) * values.shape[2], pa.int32()), flat,
                                           type=field.type.value_type)
    return pa.ListArray.from_arrays(pa.array(np.arange(0, rows + 1) * inner, pa.int32()), inner_lists, type=field.type)


def _png(rgb: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    Image.fromarray(rgb).save(buffer, format="PNG", compress_level=6)
    return buffer.getvalue()


class _DataFiles:
    """The frames' parquet files: one open writer, rolled over when the next episode would pass the size."""

    def __init__(self, root: Path, schema: pa.Schema, limit_bytes: float, chunks_size: int) -> None:
        self.root, self.schema, self.limit, self.chunks_size = root, schema, limit_bytes, chunks_size
        self.chunk = self.file = 0
        self.frames_in_file = 0
        self._sink: pa.NativeFile | None = None
        self._writer: pq.ParquetWriter | None = None

    def write(self, table: pa.Table) -> tuple[int, int]:
        if self._sink is not None and self.frames_in_file > 0:
            size = self._sink.tell()
            if size + size / self.frames_in_file * table.num_rows >= self.limit:
                self.close()
                self.chunk, self.file = _next_file(self.chunk, self.file, self.chunks_size)
        if self._writer is None:
            path = self.root / DATA_PATH.format(chunk_index=self.chunk, file_index=self.file)
            path.parent.mkdir(parents=True, exist_ok=True)
            self._sink = pa.OSFile(str(path), "wb")
            self._writer = pq.ParquetWriter(self._sink, self.schema, compression="snappy", use_dictionary=True)
            self.frames_in_file = 0
        self._writer.write_table(table)
        self.frames_in_file += table.num_rows
        return self.chunk, self.file

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
            assert self._sink is not None
            self._sink.close()
        self._writer = self._sink = None


class _VideoFiles:
    """One video feature's mp4 files: episodes appended to the open one, rolled over by size."""

    def __init__(self, root: Path, key: str, fps: int, shape: tuple[int, ...], limit_bytes: float,
                 chunks_size: int) -> None:
        self.root, self.key, self.fps, self.shape = root, key, fps, shape
        self.limit, self.chunks_size = limit_bytes, chunks_size
        self.chunk = self.file = 0
        self.current: VideoFile | None = None
        self.first: Path | None = None

    def write(self, frames: np.ndarray) -> dict[str, Any]:
        current = self.current
        if current is not None and current.frames > 0:
            if current.bytes + current.bytes / current.frames * len(frames) >= self.limit:
                current.close()
                self.chunk, self.file = _next_file(self.chunk, self.file, self.chunks_size)
                current = None
        if current is None:
            path = self.root / VIDEO_PATH.format(video_key=self.key, chunk_index=self.chunk, file_index=self.file)
            current = self.current = VideoFile(path, self.fps, self.shape[0], self.shape[1])
            self.first = self.first or path
        start = current.frames
        current.add(frames)
        prefix = f"videos/{self.key}"
        return {f"{prefix}/chunk_index": self.chunk, f"{prefix}/file_index": self.file,
                f"{prefix}/from_timestamp": start / self.fps, f"{prefix}/to_timestamp": current.frames / self.fps}

    def close(self) -> None:
        if self.current is not None:
            self.current.close()
            self.current = None


class LeRobotWriter:
    """Writes a LeRobotDataset v3.0 under ``root`` (which must be new or empty), one episode at a time.

    ``features`` are the dataset's own (the five per-frame indices are added); ``episode_columns`` name extra
    per-episode columns of the episodes table and their arrow types; ``extra_info`` lands in info.json beside
    lerobot's keys. ``close`` writes the metadata; an unclosed dataset is incomplete.
    """

    def __init__(self, root: Path, fps: int, features: Mapping[str, Feature], *, robot_type: str | None = None,
                 episode_columns: Mapping[str, pa.DataType] | None = None, extra_info: Mapping[str, Any] | None = None,
                 chunks_size: int = 1000, data_files_size_in_mb: int = 100, video_files_size_in_mb: int = 200) -> None:
        assert not any("/" in key for key in features), "feature names may not contain '/'"
        assert not set(features) & set(DEFAULT_FEATURES), "the per-frame indices are added by the writer"
        if root.exists() and any(root.iterdir()):
            raise FileExistsError(f"{root} is not empty")
        self.root, self.fps, self.robot_type = root, int(fps), robot_type
        self.features = {**features, **DEFAULT_FEATURES}
        self.episode_columns = dict(episode_columns or {})
        self.extra_info = dict(extra_info or {})
        self.sizes = {"chunks_size": chunks_size, "data_files_size_in_mb": data_files_size_in_mb,
                      "video_files_size_in_mb": video_files_size_in_mb}
        self.video_keys = [key for key, feature in self.features.items() if feature.dtype == "video"]
        stored = {key: feature for key, feature in self.features.items() if feature.dtype != "video"}
        hf = {"info": {"features": {key: feature.hf_feature() for key, feature in stored.items()}}}
        self.schema = pa.schema([feature.arrow_field(key) for key, feature in stored.items()],
                                metadata={"huggingface": json.dumps(hf)})
        self._data = _DataFiles(root, self.schema, data_files_size_in_mb * 2**20, chunks_size)
        self._videos = {key: _VideoFiles(root, key, self.fps, self.features[key].shape,
                                         video_files_size_in_mb * 2**20, chunks_size) for key in self.video_keys}
        self.tasks: dict[str, int] = {}
        self.episodes: list[dict[str, Any]] = []
        self.stats: dict[str, statistics.Stats] | None = None
        self.total_frames = 0

    def add_episode(self, values: Mapping[str, np.ndarray], task: str, metadata: Mapping[str, Any] | None = None,
                    pngs: Mapping[str, Sequence[bytes]] | None = None) -> int:
        """Append one episode: ``values`` holds every feature of the writer as an (N, *shape) array, N
        frames (images and videos (N, H, W, 3) uint8); ``metadata`` the extra episode columns; ``pngs`` the
        frames of image features already encoded as lossless PNGs of exactly those arrays (stored as they
        are, so nothing is encoded twice). Returns its index."""
        own = [key for key in self.features if key not in DEFAULT_FEATURES]
        assert set(values) == set(own), f"an episode needs exactly the features {own}, got {sorted(values)}"
        assert set(metadata or {}) == set(self.episode_columns), (sorted(metadata or {}), sorted(self.episode_columns))
        length = len(values[own[0]])
        assert length > 0, "an episode has at least one frame"
        for key, array in values.items():
            feature = self.features[key]
            expected = (length, *feature.shape) if feature.shape != (1,) else (length,)
            assert array.shape == expected, f"{key}: shape {array.shape}, expected {expected}"
            assert array.dtype == np.dtype("uint8" if feature.visual else feature.dtype), (key, array.dtype)
        episode_index = len(self.episodes)
        task_index = self.tasks.setdefault(task, len(self.tasks))
        frame_index = np.arange(length, dtype=np.int64)
        columns: dict[str, np.ndarray] = {
            **values,
            "timestamp": (frame_index / self.fps).astype(np.float32),
            "frame_index": frame_index,
            "episode_index": np.full(length, episode_index, dtype=np.int64),
            "index": np.arange(self.total_frames, self.total_frames + length, dtype=np.int64),
            "task_index": np.full(length, task_index, dtype=np.int64),
        }

        # Statistics from the raw arrays, in the features' order (images before any video encoding, as lerobot)
        episode_stats = {key: statistics.image_stats(columns[key]) if feature.visual
                         else statistics.feature_stats(columns[key]) for key, feature in self.features.items()}

        # Frames
        pngs = pngs or {}
        assert all(len(pngs[key]) == length for key in pngs), "one PNG per frame"
        arrays = [_column(field, self.features[field.name], columns[field.name], pngs.get(field.name))
                  for field in self.schema]
        chunk, file = self._data.write(pa.Table.from_arrays(arrays, schema=self.schema))
        row: dict[str, Any] = {
            "episode_index": episode_index, "tasks": [task], "length": length,
            "data/chunk_index": chunk, "data/file_index": file,
            "dataset_from_index": self.total_frames, "dataset_to_index": self.total_frames + length,
        }
        for key in self.video_keys:
            row |= self._videos[key].write(values[key])
        row |= {f"stats/{key}/{name}": value.tolist() for key, feature in episode_stats.items()
                for name, value in feature.items()}
        row |= {"meta/episodes/chunk_index": 0, "meta/episodes/file_index": 0, **(metadata or {})}
        self.episodes.append(row)
        self.stats = statistics.aggregate(self.stats, episode_stats)
        self.total_frames += length
        return episode_index

    def close(self) -> dict[str, Any]:
        """Finish the data and video files and write the metadata; returns info.json's content."""
        self._data.close()
        for videos in self._videos.values():
            videos.close()
        assert self.episodes, "a dataset has at least one episode"
        meta = self.root / "meta"
        meta.mkdir(parents=True, exist_ok=True)
        self._write_tasks()
        self._write_episodes()
        features = {key: feature.info() for key, feature in self.features.items()}
        for key in self.video_keys:
            first = self._videos[key].first
            assert first is not None
            features[key]["info"] = video_info(first)
        info = {
            "codebase_version": CODEBASE_VERSION,
            "robot_type": self.robot_type,
            "total_episodes": len(self.episodes),
            "total_frames": self.total_frames,
            "total_tasks": len(self.tasks),
            **self.sizes,
            "fps": self.fps,
            "splits": {"train": f"0:{len(self.episodes)}"},
            "data_path": DATA_PATH,
            "video_path": VIDEO_PATH if self.video_keys else None,
            "features": features,
            **self.extra_info,
        }
        (meta / "info.json").write_text(json.dumps(info, indent=4, ensure_ascii=False))
        assert self.stats is not None
        (meta / "stats.json").write_text(json.dumps(statistics.jsonable(self.stats), indent=4))
        return info

    def _write_tasks(self) -> None:
        # lerobot reads the tasks with pandas: the task strings are the frame's index, stored as pandas does.
        pandas = {"index_columns": ["__index_level_0__"],
                  "column_indexes": [{"name": None, "field_name": None, "pandas_type": "unicode",
                                      "numpy_type": "str", "metadata": {"encoding": "UTF-8"}}],
                  "columns": [{"name": "task_index", "field_name": "task_index", "pandas_type": "int64",
                               "numpy_type": "int64", "metadata": None},
                              {"name": None, "field_name": "__index_level_0__", "pandas_type": "unicode",
                               "numpy_type": "object", "metadata": None}],
                  "attributes": {}, "creator": {"library": "pyarrow", "version": pa.__version__}}
        schema = pa.schema([("task_index", pa.int64()), ("__index_level_0__", pa.large_string())],
                           metadata={"pandas": json.dumps(pandas)})
        table = pa.Table.from_arrays([pa.array(list(self.tasks.values()), pa.int64()),
                                      pa.array(list(self.tasks), pa.large_string())], schema=schema)
        pq.write_table(table, self.root / TASKS_PATH)

    def _write_episodes(self) -> None:
        names = list(self.episodes[0])
        types = {name: self.episode_columns[name] for name in names if name in self.episode_columns}
        columns = [pa.array([row[name] for row in self.episodes], type=types.get(name)) for name in names]
        path = self.root / EPISODES_PATH.format(chunk_index=0, file_index=0)
        path.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(pa.Table.from_arrays(columns, names=names), path, compression="snappy")

"""Array and image codecs: NumPy arrays as zlib-compressed ``.npy`` bytes, RGB frames as PNG.

PNG (lossless) keeps every frame exactly as rendered, so the world model trains on what the camera
saw, and a browser can show the stored bytes without any re-encoding. Level 1 zlib: at 128x128 it
is several times faster to write than the default level for a file a few percent larger.
"""

from __future__ import annotations

import io
import zlib
from typing import Any

import cv2
import numpy as np

PNG_LEVEL = 1
ARRAY_LEVEL = 1


def encode_array(array: np.ndarray) -> bytes:
    """Any non-object NumPy array as compressed bytes that keep its dtype and shape."""
    assert array.dtype != object, "object arrays cannot be stored safely"
    buffer = io.BytesIO()
    np.save(buffer, np.ascontiguousarray(array), allow_pickle=False)
    return zlib.compress(buffer.getvalue(), ARRAY_LEVEL)


def decode_array(data: bytes) -> np.ndarray:
    """The array ``encode_array`` wrote."""
    return np.load(io.BytesIO(zlib.decompress(data)), allow_pickle=False)


def encode_png(rgb: np.ndarray) -> bytes:
    """An (H, W, 3) uint8 RGB image as PNG bytes."""
    assert rgb.ndim == 3 and rgb.shape[2] == 3 and rgb.dtype == np.uint8, (rgb.shape, rgb.dtype)
    ok, buffer = cv2.imencode(".png", rgb[:, :, ::-1], [cv2.IMWRITE_PNG_COMPRESSION, PNG_LEVEL])
    assert ok, f"PNG encoding failed for an image of shape {rgb.shape}"
    return buffer.tobytes()


def decode_png(data: bytes) -> np.ndarray:
    """The (H, W, 3) uint8 RGB image of a PNG (any colour PNG; alpha is dropped)."""
    bgr = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_COLOR)
    assert bgr is not None, f"not a decodable image ({len(data)} bytes)"
    return np.ascontiguousarray(bgr[:, :, ::-1])


def encode_frames(frames: np.ndarray) -> list[bytes]:
    """(N, H, W, 3) uint8 frames as one PNG each."""
    assert frames.ndim == 4 and frames.shape[3] == 3, frames.shape
    return [encode_png(frame) for frame in frames]


def decode_frames(pngs: list[bytes]) -> np.ndarray:
    """The (N, H, W, 3) uint8 stack of a list of PNGs."""
    return np.stack([decode_png(png) for png in pngs])


def jsonable(value: Any) -> Any:
    """``value`` with NumPy scalars and arrays turned into plain Python, ready for a JSON column."""
    if isinstance(value, dict):
        return {str(key): jsonable(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(item) for item in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value

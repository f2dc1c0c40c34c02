"""Encoding what the browser is shown: change images as PNG or a heat map over a frame, trajectories as GIF or MP4."""

from __future__ import annotations

import io
import tempfile
from pathlib import Path

import numpy as np
from PIL import Image


def change_png(change: np.ndarray, size: int) -> bytes:
    """A (C, C) bool change image c_t as a white-on-black PNG upscaled (nearest) to ``size`` pixels."""
    assert change.ndim == 2 and change.shape[0] == change.shape[1], change.shape
    image = Image.fromarray(np.where(change, 255, 0).astype(np.uint8), mode="L")
    buffer = io.BytesIO()
    image.resize((size, size), Image.Resampling.NEAREST).save(buffer, format="PNG")
    return buffer.getvalue()


HEAT_STOPS = np.array([[128, 0, 38], [227, 26, 28], [253, 141, 60], [255, 220, 60]], dtype=np.float32)
"""A dark-red-to-yellow ramp (ColorBrewer's YlOrRd, saturated): where more of the neighbourhood changed, hotter."""


def change_heat(frame: np.ndarray, change: np.ndarray) -> np.ndarray:
    """The frame with its (C, C) bool change image blended over it as a heat map: the change image is
    smoothed to the frame's size (so a few changed cells read as a soft region, not blocks), coloured
    by the ramp and blended in proportion to it, leaving unchanged parts of the frame as they were."""
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8, (frame.shape, frame.dtype)
    assert change.ndim == 2 and change.shape[0] == change.shape[1], change.shape
    from PIL import ImageFilter

    size = frame.shape[0]
    cells = Image.fromarray(np.where(change, 255, 0).astype(np.uint8), mode="L")
    smooth = cells.resize((size, size), Image.Resampling.BILINEAR).filter(ImageFilter.GaussianBlur(size / change.shape[0]))
    heat = np.asarray(smooth, dtype=np.float32) / 255.0
    if heat.max() > 0:
        heat = heat / heat.max()
    position = heat * (len(HEAT_STOPS) - 1)
    low = np.floor(position).astype(int).clip(0, len(HEAT_STOPS) - 2)
    colour = HEAT_STOPS[low] + (position - low)[..., None] * (HEAT_STOPS[low + 1] - HEAT_STOPS[low])
    alpha = (0.75 * np.sqrt(heat))[..., None]
    blended = (1.0 - alpha) * frame.astype(np.float32) + alpha * colour
    return blended.clip(0, 255).astype(np.uint8)


def png_bytes(image: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    Image.fromarray(image).save(buffer, format="PNG")
    return buffer.getvalue()


def gif_bytes(frames: np.ndarray, fps: float) -> bytes:
    """(T+1, H, W, 3) uint8 frames as a looping GIF (fast-octree palettes: Pillow's default median cut
    takes seconds on busy 128x128 frames, octree tens of milliseconds)."""
    assert frames.ndim == 4 and frames.shape[-1] == 3 and frames.dtype == np.uint8, (frames.shape, frames.dtype)
    images = [Image.fromarray(frame).quantize(colors=256, method=Image.Quantize.FASTOCTREE) for frame in frames]
    buffer = io.BytesIO()
    images[0].save(
        buffer, format="GIF", save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0, optimize=False
    )
    return buffer.getvalue()


def mp4_bytes(frames: np.ndarray, fps: float) -> bytes:
    """(T+1, H, W, 3) uint8 frames as an MPEG-4 (mp4v) video, the codec OpenCV's bundled FFmpeg writes."""
    import cv2

    assert frames.ndim == 4 and frames.shape[-1] == 3 and frames.dtype == np.uint8, (frames.shape, frames.dtype)
    height, width = frames.shape[1:3]
    with tempfile.TemporaryDirectory() as directory:
        path = Path(directory) / "trajectory.mp4"
        writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"mp4v"), fps, (width, height))
        assert writer.isOpened(), "OpenCV could not open an mp4v writer"
        for frame in frames:
            writer.write(cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
        writer.release()
        return path.read_bytes()

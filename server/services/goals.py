"""Goal images: reading an upload safely (size and pixel caps, type, decoding), capture in the simulator, and the
change cells goal reaching's default phi compares."""

from __future__ import annotations

import hashlib
import io
import threading
import warnings
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image, UnidentifiedImageError
from sqlalchemy.orm import Session

from server.errors import Conflict, NotFound, TooLarge, Unprocessable, UnsupportedMedia
from storage import crud
from storage.models import Goal

ACCEPTED_TYPES = {"image/png": "PNG", "image/jpeg": "JPEG", "image/webp": "WEBP", "image/bmp": "BMP"}
"""Upload content types the lab reads, and the Pillow format each must decode as."""

CHUNK = 64 * 1024


async def read_capped(upload, limit: int) -> bytes:
    """The upload's bytes, refusing with 413 as soon as more than ``limit`` arrived (never reads it all first)."""
    parts: list[bytes] = []
    size = 0
    while chunk := await upload.read(CHUNK):
        size += len(chunk)
        if size > limit:
            raise TooLarge(f"the upload is over the limit of {limit} bytes")
        parts.append(chunk)
    return b"".join(parts)


def decode_goal_upload(data: bytes, content_type: str | None, max_pixels: int, size: int) -> np.ndarray:
    """Validate and decode an uploaded goal image into (size, size, 3) uint8 RGB.

    415 for a type the lab does not read, 413 over ``max_pixels`` (checked from the header, before any
    pixel is decoded, so a decompression bomb costs nothing), 422 when the bytes are not that image or
    carry bytes after its end (a polyglot). Accepted after conversion: CMYK, palette, 16-bit samples
    (scaled to 8 bits) and alpha (composited over black). The image is centre-cropped square and
    resized to the policy camera's size.
    """
    kind = (content_type or "").split(";")[0].strip().lower()
    if kind not in ACCEPTED_TYPES:
        raise UnsupportedMedia(f"unsupported image type {kind or 'none'!r}; send one of {', '.join(ACCEPTED_TYPES)}")
    if not data:
        raise Unprocessable("the uploaded image is empty")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            image = Image.open(io.BytesIO(data), formats=[ACCEPTED_TYPES[kind]])
            width, height = image.size
            if width * height > max_pixels:
                raise TooLarge(f"the image is {width}x{height} pixels; the limit is {max_pixels} pixels")
            image.load()
            rgb = to_rgb(image)
    except (Image.DecompressionBombError, Image.DecompressionBombWarning) as error:
        # Pillow's own guard fires inside ``open`` for images far over its limit: the same 413.
        raise TooLarge(f"the image has too many pixels to decode; the limit is {max_pixels} pixels ({error})") from error
    except UnidentifiedImageError as error:
        raise Unprocessable(unreadable_reason(data, ACCEPTED_TYPES[kind])) from error
    except (OSError, SyntaxError, ValueError) as error:
        raise Unprocessable(f"the upload is not a readable {ACCEPTED_TYPES[kind]} image: it is damaged or cut short; "
                            "save it again") from error
    trailing = trailing_bytes(data, ACCEPTED_TYPES[kind])
    if trailing:
        raise Unprocessable(f"{trailing} bytes follow the end of the {ACCEPTED_TYPES[kind]} image (a polyglot file?); "
                            "save it again as a plain image")
    if min(width, height) < 8:
        raise Unprocessable(f"the image is {width}x{height}; it needs at least 8 pixels a side")
    side = min(width, height)
    left, top = (width - side) // 2, (height - side) // 2
    square = rgb.crop((left, top, left + side, top + side)).resize((size, size), Image.Resampling.LANCZOS)
    array = np.asarray(square, dtype=np.uint8)
    assert array.shape == (size, size, 3), array.shape
    return array


def unreadable_reason(data: bytes, expected: str) -> str:
    """Why bytes sent as an ``expected`` image do not open as one, in the lab's words (Pillow's own message
    names a Python object): another image format than its type says, or no image at all."""
    try:
        with Image.open(io.BytesIO(data)) as other:
            actual = other.format
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError):
        actual = None
    if actual and actual != expected:
        return (f"the upload is not a readable {expected} image: the file is a {actual} image; "
                f"send it with its own type, or save it as {expected}")
    return (f"the upload is not a readable {expected} image: its bytes are not an image "
            "(a text file or another kind of file named like one?)")


def to_rgb(image: Image.Image) -> Image.Image:
    """An RGB copy of a decoded image of any mode. Pillow's own conversion clips 16-bit samples to
    255 (a 16-bit photo turns white), so those are scaled to 8 bits; alpha is composited over black."""
    if image.mode.startswith("I"):
        wide = np.asarray(image).astype(np.int64)
        image = Image.fromarray((np.clip(wide, 0, 65535) >> 8).astype(np.uint8), mode="L")
    if image.mode in ("RGBA", "LA", "PA") or (image.mode == "P" and "transparency" in image.info):
        rgba = image.convert("RGBA")
        return Image.alpha_composite(Image.new("RGBA", rgba.size, (0, 0, 0, 255)), rgba).convert("RGB")
    return image.convert("RGB")


def trailing_bytes(data: bytes, image_format: str) -> int:
    """How many bytes follow the image's end: after PNG's IEND chunk, JPEG's last EOI marker, or the
    RIFF size of a WebP; 0 for BMP (whose size field writers often leave wrong)."""
    if image_format == "PNG":
        offset = 8
        while offset + 8 <= len(data):
            length, chunk = int.from_bytes(data[offset : offset + 4], "big"), data[offset + 4 : offset + 8]
            offset += 12 + length
            if chunk == b"IEND":
                return max(0, len(data) - offset)
        return 0
    if image_format == "JPEG":
        end = data.rfind(b"\xff\xd9")
        return len(data) - (end + 2) if end >= 0 else 0
    if image_format == "WEBP":
        return max(0, len(data) - 8 - int.from_bytes(data[4:8], "little"))
    return 0


def encode_png(image: np.ndarray) -> bytes:
    assert image.ndim == 3 and image.shape[-1] == 3 and image.dtype == np.uint8, (image.shape, image.dtype)
    buffer = io.BytesIO()
    Image.fromarray(image).save(buffer, format="PNG")
    return buffer.getvalue()


def array_bytes(array: np.ndarray) -> bytes:
    """A simulator snapshot as ``.npy`` bytes (no pickle), how a captured goal keeps it."""
    buffer = io.BytesIO()
    np.save(buffer, np.asarray(array), allow_pickle=False)
    return buffer.getvalue()


def get_goal(session: Session, goal_id: int) -> Goal:
    goal = crud.get_goal(session, goal_id)
    if goal is None:
        raise NotFound(f"no goal with id {goal_id}")
    return goal


@dataclass(frozen=True)
class GoalChange:
    """What goal reaching's default phi (``change``) compares for a goal: the change cells set (of how many),
    the reset seed of the start frame they are measured against, and the cells tinted over the goal image."""

    cells: int
    of: int
    start_seed: int
    png: bytes


_CHANGE_CACHE: OrderedDict[tuple[str, int, str], GoalChange] = OrderedDict()
_CHANGE_LOCK = threading.Lock()
CHANGE_CACHE_SIZE = 32


def goal_change(data_dir: Path, goal: Goal) -> GoalChange:
    """f_c of ``goal``'s image against the frame a default reach's first trial starts from (the seeded reset
    ``core.goals.reach.trial_seed(0, goal.id, 0)`` of its kitchen, at the image's size), with the lab's segmenter
    and the default ChangeConfig, as ``core.goals.features.ChangeFeatures`` measures it. Cached per goal (a goal's
    image never changes). Conflict when the lab has no segmenter checkpoint yet (one is never trained here)."""
    key = (str(data_dir), goal.id, hashlib.sha256(goal.image_png).hexdigest())
    with _CHANGE_LOCK:
        if key in _CHANGE_CACHE:
            _CHANGE_CACHE.move_to_end(key)
            return _CHANGE_CACHE[key]
    change = _measure_goal_change(data_dir, goal)
    with _CHANGE_LOCK:
        _CHANGE_CACHE[key] = change
        while len(_CHANGE_CACHE) > CHANGE_CACHE_SIZE:
            _CHANGE_CACHE.popitem(last=False)
    return change


def _measure_goal_change(data_dir: Path, goal: Goal) -> GoalChange:
    from core.change import change_overlay_png
    from core.change.checkpoints import load_segmenter
    from core.goals.features import measure_goal_change
    from core.goals.reach import trial_seed

    try:
        segmenter = load_segmenter(data_dir)
    except FileNotFoundError as error:
        raise Conflict(f"the lab has no robot segmenter yet, so f_c cannot be measured: {error}") from error
    with Image.open(io.BytesIO(goal.image_png)) as stored:
        image = np.asarray(stored.convert("RGB")).copy()
    seed = trial_seed(0, goal.id, 0)
    cells = measure_goal_change(image, goal.kitchen, goal.target, seed, segmenter)
    return GoalChange(cells=int(cells.sum()), of=int(cells.size), start_seed=seed, png=change_overlay_png(image, cells))

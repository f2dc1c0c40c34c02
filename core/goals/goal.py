"""What a goal is: its image, where it came from, and (captured goals) the object state to reach."""

from __future__ import annotations

import io
from dataclasses import dataclass
from typing import Literal

import numpy as np
from PIL import Image, UnidentifiedImageError

GoalSource = Literal["captured", "uploaded"]
MAX_UPLOAD_BYTES = 10 * 1024 * 1024


@dataclass(frozen=True)
class GoalSpec:
    """A goal image x_g (H, W, 3) uint8 for the ``target`` object of ``kitchen``.

    Captured goals carry the object state at capture (``object_state``, (K,) float32) so the oracle
    can judge trials; uploaded goals have none and are judged by operators.
    """

    image: np.ndarray
    kitchen: str
    target: str
    source: GoalSource
    object_state: np.ndarray | None = None
    goal_id: int | None = None
    name: str = ""

    def __post_init__(self) -> None:
        assert self.image.ndim == 3 and self.image.shape[-1] == 3, self.image.shape
        assert self.image.dtype == np.uint8, self.image.dtype
        assert self.source in ("captured", "uploaded"), self.source
        assert self.source == "uploaded" or self.object_state is not None, "a captured goal records its object state"


def decode_goal_image(data: bytes, size: int) -> np.ndarray:
    """Validate an uploaded image (any format Pillow reads), centre-crop it square and resize it to
    ``size`` x ``size`` RGB uint8. Raises ValueError with a reason an operator can act on."""
    if not data:
        raise ValueError("the goal image is empty")
    if len(data) > MAX_UPLOAD_BYTES:
        raise ValueError(f"the goal image is {len(data)} bytes; the limit is {MAX_UPLOAD_BYTES}")
    try:
        with Image.open(io.BytesIO(data)) as image:
            image.load()
            rgb = image.convert("RGB")
    except (UnidentifiedImageError, OSError) as error:
        raise ValueError(f"not a readable image: {error}") from error
    width, height = rgb.size
    if min(width, height) < 16:
        raise ValueError(f"the goal image is {width}x{height}; it needs at least 16 pixels a side")
    side = min(width, height)
    left, top = (width - side) // 2, (height - side) // 2
    square = rgb.crop((left, top, left + side, top + side)).resize((size, size), Image.Resampling.LANCZOS)
    return np.asarray(square, dtype=np.uint8).copy()


def encode_png(image: np.ndarray) -> bytes:
    """(H, W, 3) uint8 -> PNG bytes (how goals are stored and served)."""
    assert image.ndim == 3 and image.dtype == np.uint8, (image.shape, image.dtype)
    buffer = io.BytesIO()
    Image.fromarray(image).save(buffer, format="PNG")
    return buffer.getvalue()

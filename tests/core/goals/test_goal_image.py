"""Uploaded goal images: validated, centre-cropped and resized; captured goals must carry object state."""

from __future__ import annotations

import io

import numpy as np
import pytest
from PIL import Image

from core.goals.goal import GoalSpec, decode_goal_image, encode_png


def _jpeg(width: int, height: int) -> bytes:
    image = np.zeros((height, width, 3), np.uint8)
    image[:, : width // 2] = (250, 10, 10)
    image[:, width // 2 :] = (10, 10, 250)
    buffer = io.BytesIO()
    Image.fromarray(image).save(buffer, format="JPEG", quality=95)
    return buffer.getvalue()


def test_an_upload_is_cropped_square_and_resized():
    image = decode_goal_image(_jpeg(200, 100), size=64)
    assert image.shape == (64, 64, 3) and image.dtype == np.uint8
    assert image[32, 5, 0] > 200 and image[32, 58, 2] > 200, "the centre crop keeps both halves"


def test_png_round_trip_and_greyscale_becomes_rgb():
    grey = Image.fromarray(np.full((40, 40), 128, np.uint8))
    buffer = io.BytesIO()
    grey.save(buffer, format="PNG")
    image = decode_goal_image(buffer.getvalue(), size=32)
    assert image.shape == (32, 32, 3)
    np.testing.assert_array_equal(decode_goal_image(encode_png(image), size=32), image)


@pytest.mark.parametrize(("data", "reason"), [(b"", "empty"), (b"not an image at all", "readable"),
                                              (_jpeg(8, 8), "16 pixels")])
def test_bad_uploads_are_refused_with_a_reason(data, reason):
    with pytest.raises(ValueError, match=reason):
        decode_goal_image(data, size=64)


def test_a_captured_goal_needs_its_object_state():
    image = np.zeros((8, 8, 3), np.uint8)
    with pytest.raises(AssertionError):
        GoalSpec(image=image, kitchen="kitchen1", target="knife", source="captured")
    assert GoalSpec(image=image, kitchen="kitchen1", target="knife", source="uploaded").object_state is None

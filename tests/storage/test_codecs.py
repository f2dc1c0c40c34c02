"""Array and image codecs round-trip exactly."""

from __future__ import annotations

import numpy as np
import pytest

from storage import codecs


@pytest.mark.parametrize(
    "array",
    [
        np.arange(12, dtype=np.float32).reshape(3, 4),
        np.eye(5, dtype=bool),
        np.array([], dtype=np.int64),
        np.full((2, 3, 4), 7, dtype=np.uint8),
    ],
)
def test_array_round_trip(array):
    decoded = codecs.decode_array(codecs.encode_array(array))
    assert decoded.dtype == array.dtype and decoded.shape == array.shape
    np.testing.assert_array_equal(decoded, array)


def test_arrays_compress():
    change = np.zeros((21, 32, 32), dtype=bool)
    change[:, 10:12, 10:12] = True
    assert len(codecs.encode_array(change)) < change.nbytes / 10


def test_png_round_trip_keeps_channel_order(rng):
    image = rng.integers(0, 256, (17, 23, 3), dtype=np.uint8)
    image[0, 0] = (255, 0, 0)
    png = codecs.encode_png(image)
    assert png.startswith(b"\x89PNG")
    decoded = codecs.decode_png(png)
    np.testing.assert_array_equal(decoded, image)
    assert tuple(decoded[0, 0]) == (255, 0, 0)
    np.testing.assert_array_equal(
        codecs.decode_frames(codecs.encode_frames(image[None].repeat(3, 0))), image[None].repeat(3, 0)
    )


def test_rejects_what_it_cannot_store():
    with pytest.raises(AssertionError):
        codecs.encode_array(np.array([object()]))
    with pytest.raises(AssertionError):
        codecs.encode_png(np.zeros((4, 4), dtype=np.uint8))
    with pytest.raises(AssertionError):
        codecs.decode_png(b"not a png")


def test_jsonable():
    value = {
        "success": np.bool_(True),
        "step": np.int64(3),
        "target": np.array([1.0, 2.0]),
        4: (np.float32(0.5),),
    }
    assert codecs.jsonable(value) == {"success": True, "step": 3, "target": [1.0, 2.0], "4": [0.5]}
    assert type(codecs.jsonable(np.int64(3))) is int

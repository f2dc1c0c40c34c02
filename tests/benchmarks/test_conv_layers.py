"""benchmarks/conv_layers.py: the encoder's convolutions as the model builds them, timed in each layout."""

from torch import nn

from benchmarks.conv_layers import LAYOUTS, encoder_layers, gflop, measure
from core.models.networks import ImageEncoder


def test_the_layers_are_the_encoders_own():
    convs = [layer for layer in ImageEncoder(128, 12, 256).convs if isinstance(layer, nn.Conv2d)]
    assert [(conv.in_channels, conv.out_channels) for conv in convs] == [(cin, cout) for cin, cout, _ in encoder_layers(128, 12)]
    assert [size for *_, size in encoder_layers(128, 12)] == [128, 64, 32, 16, 8]


def test_flops_count_forward_and_both_gradients():
    # 336 frames, 12 -> 24 at 64²: 32² outputs x 24 x (12 x 16) multiply-adds per frame, three passes.
    assert abs(gflop(336, 12, 24, 64) - 3 * 2 * 336 * 32 * 32 * 24 * 12 * 16 / 1e9) < 1e-9
    assert gflop(336, 3, 12, 128) == 2 * 2 * 336 * 64 * 64 * 12 * 3 * 16 / 1e9


def test_every_layout_is_timed_on_a_small_batch():
    rows = measure(frames=4, size=32, depth=4, repeats=1)
    assert [(row["cin"], row["cout"]) for row in rows] == [(3, 4), (4, 8), (8, 16)]
    assert all(row[f"{name}_ms"] > 0 for row in rows for name, *_ in LAYOUTS)

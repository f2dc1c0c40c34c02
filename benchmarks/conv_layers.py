"""The world-model encoder's convolutions one by one: forward and backward on a world-model batch's frames, in
the layouts torch offers (oneDNN channels-last, oneDNN NCHW, torch's native NCHW), with the arithmetic rate of
each (docs/science.md §27: whether the update is bound by arithmetic on the machine at hand).

    python -m benchmarks.conv_layers [--frames 336] [--size 128] [--json]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import warnings

import torch
from torch import nn

from benchmarks.models import _median_ms
from core.models import WorldModelConfig

LAYOUTS = (("onednn_channels_last", True, torch.channels_last), ("onednn_nchw", True, torch.contiguous_format),
           ("native_nchw", False, torch.contiguous_format))


def encoder_layers(size: int, depth: int) -> list[tuple[int, int, int]]:
    """(in channels, out channels, input size) of ``core.models.networks.ImageEncoder``'s 4x4 / 2 convolutions."""
    layers, channels = [], 3
    for stage in range(int(math.log2(size // 4))):
        width = depth * 2**stage
        layers.append((channels, width, size >> stage))
        channels = width
    return layers


def gflop(frames: int, cin: int, cout: int, size: int) -> float:
    """Forward plus backward of one 4x4 / 2 convolution (2 flops a multiply-add); the image layer needs no
    input gradient."""
    forward = 2.0 * frames * (size // 2) ** 2 * cout * cin * 16
    return forward * (2 if cin == 3 else 3) / 1e9


@contextlib.contextmanager
def _onednn(enabled: bool):
    """oneDNN on or off; the switch also sets oneDNN's TF32 flag, which warns on a machine without an Intel GPU."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        with torch.backends.mkldnn.flags(enabled=enabled):
            yield


def measure(frames: int = 336, size: int = 128, depth: int | None = None, repeats: int = 3) -> list[dict[str, float]]:
    depth = depth or WorldModelConfig().conv_depth
    rows = []
    for cin, cout, width in encoder_layers(size, depth):
        row: dict[str, float] = {"cin": cin, "cout": cout, "size": width, "gflop": gflop(frames, cin, cout, width)}
        for name, onednn, layout in LAYOUTS:
            with _onednn(onednn):
                conv = nn.Conv2d(cin, cout, 4, stride=2, padding=1).to(memory_format=layout)  # type: ignore[call-overload]
                inputs = torch.randn(frames, cin, width, width).contiguous(memory_format=layout).requires_grad_(cin != 3)
                row[f"{name}_ms"] = _median_ms(lambda conv=conv, inputs=inputs: conv(inputs).sum().backward(), repeats)[1]
        row["gflop_per_s"] = row["gflop"] / (row["onednn_channels_last_ms"] / 1000.0)
        rows.append(row)
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=336, help="frames per update (batch x (length + 1))")
    parser.add_argument("--size", type=int, default=128, help="the encoder's input size")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (the grid runs one)")
    parser.add_argument("--json", action="store_true", help="one JSON object per layer")
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    for row in measure(args.frames, args.size):
        if args.json:
            print(json.dumps(row))
        else:
            times = " | ".join(f"{name} {row[f'{name}_ms']:.0f} ms" for name, *_ in LAYOUTS)
            print(f"{row['cin']:>3} -> {row['cout']:<3} at {row['size']:>3}²: {row['gflop']:.1f} GFLOP; {times}; "
                  f"{row['gflop_per_s']:.0f} GFLOP/s channels-last")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

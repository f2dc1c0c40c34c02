"""Careless and hostile goal uploads, built cheaply: each a (name, bytes, content type, expected status)."""

from __future__ import annotations

import io
import struct
import zipfile
import zlib
from dataclasses import dataclass

import numpy as np
from PIL import Image

BOMB_SIDE = 20_000


@dataclass(frozen=True)
class Upload:
    """One upload case: what is sent and the status a lab answers (2xx: stored after conversion)."""

    name: str
    filename: str
    content: bytes
    content_type: str
    status: int


def _picture(mode: str = "RGB", size: int = 96) -> Image.Image:
    pixels = np.random.default_rng(size).integers(0, 256, (size, size, 3), dtype=np.uint8)
    return Image.fromarray(pixels).convert(mode)


def encode(image: Image.Image, image_format: str) -> bytes:
    buffer = io.BytesIO()
    image.save(buffer, format=image_format)
    return buffer.getvalue()


def _chunk(kind: bytes, payload: bytes) -> bytes:
    return struct.pack(">I", len(payload)) + kind + payload + struct.pack(">I", zlib.crc32(kind + payload))


def bomb_png(side: int = BOMB_SIDE, rows_per_block: int = 100) -> bytes:
    """A valid side x side RGB PNG of zeros (1.2 GB of pixels at 20000²) in about a megabyte, made in
    milliseconds: one deflate block of ``rows_per_block`` zero rows, ended by a full flush (so it stands
    alone), repeated; the zlib checksum of n zero bytes is (n mod 65521) << 16 | 1."""
    assert side % rows_per_block == 0, (side, rows_per_block)
    raw_row = 1 + 3 * side
    compressor = zlib.compressobj(9, zlib.DEFLATED, -15)
    block = compressor.compress(bytes(raw_row * rows_per_block)) + compressor.flush(zlib.Z_FULL_FLUSH)
    ending = zlib.compressobj(9, zlib.DEFLATED, -15).flush()
    checksum = struct.pack(">I", ((raw_row * side) % 65521) << 16 | 1)
    stream = b"\x78\xda" + block * (side // rows_per_block) + ending + checksum
    header = struct.pack(">IIBBBBB", side, side, 8, 2, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", header) + _chunk(b"IDAT", stream) + _chunk(b"IEND", b"")


def sixteen_bit_png() -> bytes:
    """A 16-bit greyscale ramp from black to white."""
    ramp = np.linspace(0, 65535, 96 * 96).reshape(96, 96).astype(np.uint16)
    return encode(Image.fromarray(ramp), "PNG")


def polyglot_png() -> bytes:
    """A valid PNG with a ZIP archive (holding an HTML page) appended after IEND: a PNG/ZIP polyglot."""
    archive = io.BytesIO()
    with zipfile.ZipFile(archive, "w") as bundle:
        bundle.writestr("index.html", "<script>alert(document.cookie)</script>")
    return encode(_picture(), "PNG") + archive.getvalue()


def bad_uploads() -> list[Upload]:
    """The uploads a lab refuses, and nothing of them is stored."""
    png, jpeg = encode(_picture(), "PNG"), encode(_picture(), "JPEG")
    return [
        Upload("not an image", "notes.png", b"these are my lab notes, not a picture\n" * 8, "image/png", 422),
        Upload("a text file", "notes.txt", b"plain text", "text/plain", 415),
        Upload("truncated PNG", "cut.png", png[: len(png) // 2], "image/png", 422),
        Upload("truncated JPEG", "cut.jpg", jpeg[: len(jpeg) // 2], "image/jpeg", 422),
        Upload("zero bytes", "empty.png", b"", "image/png", 422),
        Upload("a JPEG sent as PNG", "photo.png", jpeg, "image/png", 422),
        Upload("20000x20000 PNG", "bomb.png", bomb_png(), "image/png", 413),
        Upload("PNG/ZIP polyglot", "poly.png", polyglot_png(), "image/png", 422),
    ]


def converted_uploads() -> list[Upload]:
    """Uploads a lab accepts after converting them to RGB: CMYK, 16-bit and alpha."""
    with_alpha = _picture("RGBA")
    with_alpha.putalpha(Image.linear_gradient("L").resize(with_alpha.size))
    return [
        Upload("CMYK JPEG", "cmyk.jpg", encode(_picture("CMYK"), "JPEG"), "image/jpeg", 201),
        Upload("16-bit PNG", "deep.png", sixteen_bit_png(), "image/png", 201),
        Upload("RGBA PNG", "alpha.png", encode(with_alpha, "PNG"), "image/png", 201),
    ]


def multipart_stream(total_bytes: int, boundary: str = "alanboundary", chunk: int = 1 << 20):
    """A multipart goal upload whose file part is ``total_bytes`` of zeros, yielded a megabyte at a time."""
    yield (
        f"--{boundary}\r\nContent-Disposition: form-data; name=\"kitchen\"\r\n\r\nkitchen1\r\n"
        f"--{boundary}\r\nContent-Disposition: form-data; name=\"target\"\r\n\r\ncabinet\r\n"
        f"--{boundary}\r\nContent-Disposition: form-data; name=\"file\"; filename=\"huge.png\"\r\n"
        "Content-Type: image/png\r\n\r\n"
    ).encode()
    block = bytes(chunk)
    for start in range(0, total_bytes, chunk):
        yield block[: min(chunk, total_bytes - start)]
    yield f"\r\n--{boundary}--\r\n".encode()

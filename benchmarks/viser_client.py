"""A headless Viser browser: a websocket that the view serves as a client, for the tests and benchmarks.viser."""

from __future__ import annotations

import threading
import time

import msgspec
import viser
from viser._messages import GuiUpdateMessage, Message, ViewerCameraMessage
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect
from websockets.typing import Subprotocol


class HeadlessClient:
    """Connects to a Viser server as its web client does (same subprotocol), reports a camera (viser counts
    a client as connected from its first camera message), then reads and drops what it is sent: the
    server builds its per-client GUI and scene for it as for a browser."""

    def __init__(self, port: int, host: str = "127.0.0.1", headers: dict[str, str] | None = None) -> None:
        # ``headers`` go with the websocket's opening request, as a reverse proxy adds X-Forwarded-For.
        self.socket = connect(f"ws://{host}:{port}", subprotocols=[Subprotocol(f"viser-v{viser.__version__}")], max_size=None,
                              open_timeout=30, additional_headers=headers)
        self.received = 0
        camera = ViewerCameraMessage(
            wxyz=(1.0, 0.0, 0.0, 0.0), position=(2.0, 0.0, 1.5), fov=1.0, near=0.01, far=100.0, image_height=720,
            image_width=1100, look_at=(0.0, 0.0, 0.5), up_direction=(0.0, 0.0, 1.0),
        )
        self.send(camera)
        self._reader = threading.Thread(target=self._drain, name="alan-viser-headless", daemon=True)
        self._reader.start()

    def send(self, message: Message) -> None:
        self.socket.send(msgspec.msgpack.encode(message.as_serializable_dict()))

    def update(self, uuid: str, **values: object) -> None:
        """What a browser sends when an input with id ``uuid`` changes; a button's click is ``value=True``."""
        self.send(GuiUpdateMessage(uuid, dict(values)))

    def _drain(self) -> None:
        try:
            for _message in self.socket:
                self.received += 1
        except ConnectionClosed:
            pass

    def close(self) -> None:
        self.socket.close()
        self._reader.join(timeout=10)

    def __enter__(self) -> HeadlessClient:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()


def wait_for_session(view, before: set[int], timeout: float = 120.0):
    """The ``ClientSession`` that ``view`` built for a client connected after ``before`` (session ids)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        new = set(view.sessions) - before
        if new:
            return view.sessions[new.pop()]
        time.sleep(0.1)
    raise AssertionError(f"no session was built for the new client within {timeout} s (view status {view.status})")

"""The in-process event bus behind the Server-Sent Events stream: worker threads publish, clients listen."""

from __future__ import annotations

import asyncio
import itertools
import json
import threading
from collections import deque
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Event:
    """One event on the bus: a monotonically increasing id, a kind ("job", "progress", ...) and a JSON body."""

    id: int
    kind: str
    data: dict[str, Any]

    def to_sse(self) -> str:
        """The event in the text/event-stream wire format."""
        return f"id: {self.id}\nevent: {self.kind}\ndata: {json.dumps(self.data, default=str)}\n\n"


class Subscription:
    """One listener's queue; events arrive from any thread, the listener awaits them on its own loop."""

    def __init__(self, loop: asyncio.AbstractEventLoop, capacity: int) -> None:
        self.loop = loop
        self.queue: asyncio.Queue[Event] = asyncio.Queue(maxsize=capacity)
        self.dropped = 0

    def _offer(self, event: Event) -> None:
        # A slow client loses events rather than growing memory without bound; it can
        # reconnect with Last-Event-ID to replay what the bus still remembers.
        try:
            self.queue.put_nowait(event)
        except asyncio.QueueFull:
            self.dropped += 1

    async def get(self, timeout: float) -> Event | None:
        """The next event, or None after ``timeout`` seconds without one."""
        try:
            return await asyncio.wait_for(self.queue.get(), timeout)
        except TimeoutError:
            return None


class EventBus:
    """Thread-safe publish/subscribe with a bounded history for reconnecting clients."""

    def __init__(self, history: int = 1000, capacity: int = 1000) -> None:
        self._lock = threading.Lock()
        self._ids = itertools.count(1)
        self._history: deque[Event] = deque(maxlen=history)
        self._subscribers: set[Subscription] = set()
        self._capacity = capacity

    def publish(self, kind: str, data: dict[str, Any]) -> Event:
        """Record an event and hand it to every subscriber; safe to call from worker threads."""
        with self._lock:
            event = Event(next(self._ids), kind, data)
            self._history.append(event)
            subscribers = list(self._subscribers)
        for subscription in subscribers:
            try:
                subscription.loop.call_soon_threadsafe(subscription._offer, event)
            except RuntimeError:
                # The listener's loop has closed; it will unsubscribe itself or is already gone.
                self.unsubscribe(subscription)
        return event

    def subscribe(self, after: int | None = None) -> tuple[Subscription, list[Event]]:
        """A new subscription on the running loop, plus the remembered events with id > ``after``."""
        subscription = Subscription(asyncio.get_running_loop(), self._capacity)
        with self._lock:
            self._subscribers.add(subscription)
            backlog = [e for e in self._history if after is not None and e.id > after]
        return subscription, backlog

    def unsubscribe(self, subscription: Subscription) -> None:
        with self._lock:
            self._subscribers.discard(subscription)

    @property
    def subscriber_count(self) -> int:
        with self._lock:
            return len(self._subscribers)

    def recent(self) -> list[Event]:
        """The remembered history, oldest first."""
        with self._lock:
            return list(self._history)

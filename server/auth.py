"""Operator authentication: the first operator's token on first start, checking a presented token, the
authenticated-operator cache, the signed session cookie and the limit on failed attempts."""

from __future__ import annotations

import base64
import hashlib
import hmac
import os
import secrets
import sys
import threading
import time
from collections import OrderedDict, deque
from collections.abc import Callable
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

import sqlalchemy as sa
from sqlalchemy.orm import Session, sessionmaker

from storage import crud
from storage.models import Operator

FIRST_OPERATOR = "operator"
Clock = Callable[[], float]


def authenticate(session: Session, token: str) -> Operator | None:
    """The operator owning ``token``, or None: looked up by SHA-256, confirmed in constant time."""
    return crud.operator_by_token(session, token)


def add_operator(session: Session, name: str) -> tuple[Operator, str]:
    """Create an operator and return it with its token, which is never stored or shown again."""
    name = name.strip()
    if not name or len(name) > 64:
        raise ValueError("an operator name is 1 to 64 characters")
    return crud.create_operator(session, name)


def ensure_first_operator(session: Session, token_path: Path) -> str | None:
    """On a lab's first start, create the first operator and write its token to ``token_path`` (mode 0600).

    Returns the new token (the caller prints it once), or None when operators already exist.
    """
    if session.scalar(sa.select(sa.func.count()).select_from(Operator)):
        return None
    _, token = add_operator(session, FIRST_OPERATOR)
    _write_secret(token_path, token + "\n")
    return token


def announce_first_token(token: str, token_path: Path) -> None:
    """Print the first token once, to the terminal that started the lab (never to the log)."""
    print(f"ALAN Lab: first operator token (also in {token_path}):\n  {token}", file=sys.stderr, flush=True)


def _write_secret(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    descriptor = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(descriptor, "w") as handle:
        handle.write(text)


@dataclass(frozen=True)
class AuthenticatedOperator:
    """Who a request acts for, as the cache keeps it: an immutable copy of the operator's row."""

    id: int
    name: str
    created_at: datetime
    token_hash: str

    @classmethod
    def of(cls, operator: Operator) -> AuthenticatedOperator:
        return cls(id=operator.id, name=operator.name, created_at=operator.created_at, token_hash=operator.token_hash)


class OperatorCache:
    """Authenticated operators by token hash and by id for ``ttl_s`` seconds, so that a request under load
    costs no database read to authenticate. What the database says is at most ``ttl_s`` old: a rotated
    or removed token (``alan operator``, another process) stops working within that time. Unknown
    tokens are never cached (a new operator works at once; guesses meet the failure limit instead)."""

    def __init__(self, sessions: sessionmaker[Session], ttl_s: float, clock: Clock = time.monotonic,
                 capacity: int = 4096) -> None:
        self.sessions, self.ttl_s, self.clock, self.capacity = sessions, ttl_s, clock, capacity
        self._entries: OrderedDict[tuple[str, str | int], tuple[float, AuthenticatedOperator | None]] = OrderedDict()
        self._lock = threading.Lock()

    def cached_token(self, token: str) -> AuthenticatedOperator | None:
        """The operator of ``token`` when the cache holds it fresh, else None (then call ``by_token``)."""
        return self._fresh(("token", crud.hash_token(token)))

    def by_token(self, token: str) -> AuthenticatedOperator | None:
        digest = crud.hash_token(token)
        found = self._fresh(("token", digest))
        if found is None:
            with self.sessions() as session:
                operator = authenticate(session, token)
                found = AuthenticatedOperator.of(operator) if operator is not None else None
            if found is not None:
                self._keep(("token", digest), found)
        return found

    def cached_id(self, operator_id: int) -> tuple[bool, AuthenticatedOperator | None]:
        """(known, operator) for an id: known is False when the cache must ask the database (``by_id``)."""
        with self._lock:
            entry = self._entries.get(("id", operator_id))
            if entry is None or entry[0] <= self.clock():
                return False, None
            return True, entry[1]

    def by_id(self, operator_id: int) -> AuthenticatedOperator | None:
        known, found = self.cached_id(operator_id)
        if known:
            return found
        with self.sessions() as session:
            operator = session.get(Operator, operator_id)
            found = AuthenticatedOperator.of(operator) if operator is not None else None
        # A removed operator is remembered as gone too: a cookie names an id, and ids are not guessed.
        self._keep(("id", operator_id), found)
        return found

    def _fresh(self, key: tuple[str, str | int]) -> AuthenticatedOperator | None:
        with self._lock:
            entry = self._entries.get(key)
            return entry[1] if entry is not None and entry[0] > self.clock() else None

    def _keep(self, key: tuple[str, str | int], operator: AuthenticatedOperator | None) -> None:
        with self._lock:
            self._entries[key] = (self.clock() + self.ttl_s, operator)
            self._entries.move_to_end(key)
            while len(self._entries) > self.capacity:
                self._entries.popitem(last=False)


def session_key(path: Path, configured: str | None) -> bytes:
    """The session cookies' signing key: ``configured`` (``ALAN_SESSION_KEY``) when given, else the data
    directory's own, made on first use (mode 0600), so that cookies outlive a restart of the lab."""
    if configured:
        return configured.encode("utf-8")
    if not path.exists():
        _write_secret(path, secrets.token_urlsafe(32) + "\n")
    return path.read_text().strip().encode("utf-8")


class SessionCookies:
    """``alan_session`` values: ``<operator id>.<expiry, unix s>.<signature>``, the signature an HMAC-SHA256
    over the id, the expiry and the operator's current token hash. The token itself is never in it; a
    rotated or removed token invalidates every cookie made from it (checked through the operator cache)."""

    NAME = "alan_session"

    def __init__(self, key: bytes, lifetime_s: int, clock: Clock = time.time) -> None:
        assert 0 < lifetime_s <= 12 * 3600, f"a session lasts at most 12 h, got {lifetime_s} s"
        self.key, self.lifetime_s, self.clock = key, lifetime_s, clock

    def issue(self, operator: AuthenticatedOperator) -> str:
        expires = int(self.clock()) + self.lifetime_s
        return f"{operator.id}.{expires}.{self._sign(operator.id, expires, operator.token_hash)}"

    def claimed_id(self, value: str) -> int | None:
        """The operator id a well-formed, unexpired cookie names (not yet verified: see ``verify``)."""
        parts = value.split(".")
        if len(parts) != 3 or not parts[0].isdigit() or not parts[1].isdigit() or len(parts[0]) > 19:
            return None
        return int(parts[0]) if int(parts[1]) > self.clock() else None

    def verify(self, value: str, operator: AuthenticatedOperator | None) -> bool:
        """Whether ``value`` was issued by this lab for ``operator`` (its current token) and has not expired."""
        operator_id = self.claimed_id(value)
        if operator is None or operator_id != operator.id:
            return False
        expires, signature = value.split(".")[1:]
        return hmac.compare_digest(signature, self._sign(operator.id, int(expires), operator.token_hash))

    def _sign(self, operator_id: int, expires: int, token_hash: str) -> str:
        message = f"{operator_id}.{expires}.{token_hash}".encode()
        digest = hmac.new(self.key, message, hashlib.sha256).digest()
        return base64.urlsafe_b64encode(digest).rstrip(b"=").decode("ascii")


class FailureLimit:
    """At most ``limit`` failed authentications per client address in any ``window_s`` seconds; past that
    the address is refused (429) until its oldest failure in the window has aged out."""

    def __init__(self, limit: int, window_s: float, clock: Clock = time.monotonic, capacity: int = 10_000) -> None:
        self.limit, self.window_s, self.clock, self.capacity = limit, window_s, clock, capacity
        self._failures: OrderedDict[str, deque[float]] = OrderedDict()
        self._lock = threading.Lock()

    def retry_after(self, address: str) -> float:
        """Seconds until ``address`` may try again; 0 when it may now."""
        with self._lock:
            failures = self._recent(address)
            if failures is None or len(failures) < self.limit:
                return 0.0
            return max(0.0, failures[-self.limit] + self.window_s - self.clock())

    def failed(self, address: str) -> None:
        with self._lock:
            failures = self._recent(address)
            if failures is None:
                failures = self._failures[address] = deque(maxlen=self.limit)
                while len(self._failures) > self.capacity:
                    self._failures.popitem(last=False)
            failures.append(self.clock())
            self._failures.move_to_end(address)

    def _recent(self, address: str) -> deque[float] | None:
        failures = self._failures.get(address)
        if failures is not None:
            horizon = self.clock() - self.window_s
            while failures and failures[0] <= horizon:
                failures.popleft()
        return failures

"""Each browser's own games and training runs, bounded in number and expiring when idle.

A browser is known by a random session id in a cookie. The store holds at most
``Limits.sessions`` sessions (the least recently seen goes first) and each session at
most ``Limits.games`` games and ``Limits.runs`` training runs (the oldest goes first),
so memory has a bound whatever clients do; a session idle for ``Limits.idle_seconds``
is dropped.
"""

from __future__ import annotations

import secrets
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Any, Generic, TypeVar

T = TypeVar("T")


@dataclass(frozen=True)
class Limits:
    sessions: int = 1_000
    games: int = 16  # a session's games
    runs: int = 4  # a session's training runs
    idle_seconds: float = 1_800.0
    episodes_per_request: int = 1_000_000  # training episodes one request may ask for
    stream_seconds: float = 30.0  # seconds of work one stream may do
    # A stream sends the whole state (the tables, the policies, the certificate) at
    # most once a second, and never more than a third of the time (a traffic run's
    # costs 1.6 s): its other events carry the episodes, the steps and the curve.
    full_state_seconds: float = 1.0


class Bounded(Generic[T]):
    """An insertion-ordered map that forgets its oldest entry past ``limit``."""

    def __init__(self, limit: int) -> None:
        self.limit = limit
        self.items: OrderedDict[str, T] = OrderedDict()

    def add(self, item: T) -> str:
        key = secrets.token_hex(8)
        self.items[key] = item
        while len(self.items) > self.limit:
            self.items.popitem(last=False)
        return key

    def get(self, key: str) -> T | None:
        return self.items.get(key)


@dataclass
class Session:
    games: Bounded[Any]
    runs: Bounded[Any]
    seen: float = field(default_factory=time.monotonic)
    lock: threading.Lock = field(default_factory=threading.Lock)


class SessionStore:
    """Sessions by id; thread-safe (the server runs requests on threads)."""

    def __init__(self, limits: Limits) -> None:
        self.limits = limits
        self._sessions: OrderedDict[str, Session] = OrderedDict()
        self._lock = threading.Lock()

    def discard(self, sid: str) -> None:
        """Forget session ``sid`` (one made for a request that failed: its cookie was
        never sent, so nobody could come back to it)."""
        with self._lock:
            self._sessions.pop(sid, None)

    def get_or_create(self, sid: str | None) -> tuple[str, Session]:
        now = time.monotonic()
        with self._lock:
            self._expire(now)
            if sid is not None and sid in self._sessions:
                session = self._sessions[sid]
                self._sessions.move_to_end(sid)
            else:
                sid = secrets.token_urlsafe(16)
                session = Session(Bounded(self.limits.games), Bounded(self.limits.runs))
                self._sessions[sid] = session
                while len(self._sessions) > self.limits.sessions:
                    self._sessions.popitem(last=False)
            session.seen = now
            return sid, session

    def _expire(self, now: float) -> None:
        idle = [k for k, s in self._sessions.items() if now - s.seen > self.limits.idle_seconds]
        for k in idle:
            del self._sessions[k]

    def __len__(self) -> int:
        return len(self._sessions)

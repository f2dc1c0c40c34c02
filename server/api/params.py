"""Bounded path and query parameters: ids fit the id columns on every backend, so no id reaches the database unchecked.

The id columns are INTEGER: 64 bits on SQLite, 32 on PostgreSQL, which refuses a larger value bound to one
("integer out of range") rather than finding nothing. So the bound is PostgreSQL's, on both.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import Path, Query
from pydantic import Field

MAX_ID = 2**31 - 1

PathId = Annotated[int, Path(ge=0, le=MAX_ID)]
"""A row id in the path; an id that names nothing is a 404, one out of range a 422."""

QueryId = Annotated[int | None, Query(ge=0, le=MAX_ID)]
"""An optional row id filter in the query string."""

QueryIds = Annotated[list[Annotated[int, Field(ge=0, le=MAX_ID)]], Query()]
"""A repeatable row id filter (``?run_id=1&run_id=2``)."""

Step = Annotated[int, Path(ge=0, le=MAX_ID, description="step t of the trajectory, 0..T")]

Fps = Annotated[float, Query(ge=0.5, le=60, description="frames per second of an animation (0.5 to 60)")]
"""An animation's frame rate: bounded so that the GIF's frame duration and the MP4 writer stay valid."""

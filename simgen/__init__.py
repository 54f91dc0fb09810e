"""simgen: synthetic multi-object robot logs from a 2-D physics arena (pymunk)."""

from __future__ import annotations

__all__: list[str] = []

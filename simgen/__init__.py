"""simgen: synthetic multi-object robot logs from a 2-D physics arena (pymunk)."""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["__version__"]

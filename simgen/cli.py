"""The `simgen` command (placeholder until the simgen issue lands)."""

from __future__ import annotations


def main() -> None:
    raise SystemExit("simgen: not built yet")

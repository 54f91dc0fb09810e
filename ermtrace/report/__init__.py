"""Reports: report.json (versioned schema), curves tables, and a self-contained report.html."""

from __future__ import annotations

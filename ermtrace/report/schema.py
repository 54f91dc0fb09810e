"""The report.json schema: its version, where it lives, and validation.

The schema file ships inside the package (``report.schema.json``) so that any
installed ermtrace can check a report it or another version wrote. Bump
``SCHEMA_VERSION`` (and the schema's ``schema_version`` const) on any change that
an existing reader could misread; docs/report-schema.md lists the versions.
"""

from __future__ import annotations

import json
from functools import cache
from importlib import resources
from typing import Any

# jsonschema is imported by the functions that validate: a run does not validate its
# own report (the tests do), so the analyze path does not pay its import.

SCHEMA_NAME = "ermtrace-report"
SCHEMA_VERSION = 2

TOP_REJECTED = 10
"""Rejected pairs each ERM slice lists in report.json (``merge_record.rejected``) unless
``AnalysisConfig.top_rejected`` says otherwise; every pair is in pairs.parquet."""

PAIR_TABLE_FORMS = ("full", "compact")
"""How pairs.parquet stores the pairs (``AnalysisConfig.pair_table``, the first the
default; ``ermtrace/report/pair_file.py``): exactly, or float32 without the derived
columns."""


@cache
def load_schema() -> dict[str, Any]:
    """The report schema as a dict (JSON Schema draft 2020-12)."""
    text = resources.files("ermtrace.report").joinpath("report.schema.json").read_text("utf-8")
    return json.loads(text)


def validate(report: dict[str, Any]) -> None:
    """Raise ``jsonschema.ValidationError`` if ``report`` does not follow the schema."""
    import jsonschema

    schema = load_schema()
    validator = jsonschema.Draft202012Validator(
        schema, format_checker=jsonschema.Draft202012Validator.FORMAT_CHECKER
    )
    validator.validate(report)


def errors(report: dict[str, Any]) -> list[str]:
    """Every schema violation in ``report``, one line each (empty when valid)."""
    import jsonschema

    validator = jsonschema.Draft202012Validator(load_schema())
    return [
        f"{'/'.join(str(p) for p in err.absolute_path) or '<root>'}: {err.message}"
        for err in sorted(validator.iter_errors(report), key=lambda e: list(e.absolute_path))
    ]

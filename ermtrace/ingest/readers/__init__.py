"""Readers: one per container format. Message logs expose a :class:`MessageSource`;
tables (CSV, Parquet) are read straight into a trace or an observations table."""

"""Benchmarks: `python -m bench` (or `make bench`) runs every bench_*.py module.

Each module has ``main(quick: bool) -> None`` and prints ratios against a baseline
measured in the same run, never absolute targets: machines here are shared.
"""

"""Benchmarks: each module prints its numbers as ratios against a baseline run in the same
process.  Run one with ``python -m benchmarks.bench_<area>`` or all with ``python -m benchmarks``.
They are never part of the test suite and never assert wall-clock times.
"""

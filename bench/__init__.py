"""Benchmarks run by ``mars bench NAME``: one module per benchmark, each with ``run(args) -> dict``."""

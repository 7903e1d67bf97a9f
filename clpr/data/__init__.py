"""Data: on-disk formats of the real benchmarks, prepared artifacts, shared preprocessing."""

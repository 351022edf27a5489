"""Offline tools behind the CLI: decode/encode tables, benchmarks, replay."""

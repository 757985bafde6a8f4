"""Benchmark metrics and experiments."""

"""Benchmarks: commands that time the hot paths and write JSON (never asserted in tests)."""

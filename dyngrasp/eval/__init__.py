"""Benchmarks and evaluation harnesses behind `dyngrasp bench ...` and `dyngrasp eval ...`."""

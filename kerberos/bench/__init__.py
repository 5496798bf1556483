"""Benchmarks: measured on this machine, reported with the floor they are compared to."""

"""Benchmarks and evaluations run again by users and maintainers (`make bench`).

Run each from the repository root as a module, e.g. `python -m bench.scale --help`; what they
share is in `bench.common`, investigations still in use in `bench.diagnostics`.
"""

"""Benchmarks behind ``dp3 bench``: one module per kind, each with ``register(subparsers)``."""

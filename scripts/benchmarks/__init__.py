"""The sections of scripts/bench.py, a module each (see bench.py's docstring for every figure)."""

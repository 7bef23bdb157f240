"""Benchmarks of cra-lang against other implementations; `cra bench` runs them.

Modules here may depend on optional extras (pyrewardmachines for `machine`); they import them
lazily so that importing this package costs nothing.
"""

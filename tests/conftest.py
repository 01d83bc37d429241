"""Test-suite settings: property tests are derandomised so every run checks the same cases."""

from hypothesis import settings

settings.register_profile("houston", derandomize=True, deadline=None, print_blob=True)
settings.load_profile("houston")

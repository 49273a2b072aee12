"""Shared fixtures. Hypothesis profile: deterministic and bounded so the suite's time is predictable."""

from hypothesis import settings

settings.register_profile("ci", max_examples=40, deadline=None, derandomize=True)
settings.load_profile("ci")

"""Shared fixtures and the suite's split over processes. Hypothesis profile: deterministic and bounded so the
suite's time is predictable."""

import pytest
from hypothesis import settings

settings.register_profile("ci", max_examples=40, deadline=None, derandomize=True)
settings.load_profile("ci")


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """Under pytest-xdist's ``--dist loadgroup`` (``make test``) each test file runs in one worker, so a module's
    fixtures are built once; files marked ``xdist_group`` share a worker (the Ray modules: one local cluster at a
    time)."""
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(item.nodeid.split("::")[0]))

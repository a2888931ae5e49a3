"""Test-wide settings: CI runs hypothesis derandomized, so a run is repeatable; `make test`
(--dist loadgroup) keeps each file's tests in one process unless the file groups them itself."""

import os

import pytest
from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


def pytest_collection_modifyitems(items):
    """A test without an xdist_group mark goes with its file (as --dist loadfile would send it),
    so a file's module-scoped runs are made once; a file whose runs are long marks groups of its
    own so that the two processes share them (test_diagram.py's halves)."""
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(item.nodeid.split("::")[0]))

"""Shared by the unit tests and the notebooks run by nbval.

Under pytest-xdist (``make test`` runs ``-n auto --dist loadgroup``), every
cell of one notebook must run in one kernel, in order: the cells of a
notebook are put in one group, which xdist keeps on one worker. Unit tests
are spread one by one.
"""

import pytest


def pytest_collection_modifyitems(items):
    for item in items:
        if item.nodeid.split("::")[0].endswith(".ipynb"):
            item.add_marker(pytest.mark.xdist_group(item.nodeid.split("::")[0]))

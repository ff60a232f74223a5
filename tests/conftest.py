import os

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")


def pytest_collection_modifyitems(config, items):
    """Keep the tests that share a module's fixtures on one pytest-xdist worker.

    ``make test`` runs ``pytest -n 2 --dist loadgroup``: a test that uses a module- or
    session-scoped fixture joins its module's group, so an expensive shared fixture (a design and
    its hit tables, a browser, a server, the reference runs of the interrupt trials) is built once
    per run, not once per worker that got one of its tests. The other tests are spread one by one,
    as ``--dist load`` does. Without ``--dist loadgroup`` the mark does nothing.
    """
    for item in items:
        info = getattr(item, "_fixtureinfo", None)
        if info is None:
            continue
        shared = [d[-1] for d in info.name2fixturedefs.values() if d]
        # the project's own fixtures only (pytest's tmp_path_factory is session-scoped, and cheap)
        if any(d.baseid and d.scope in ("module", "package", "session") for d in shared):
            item.add_marker(pytest.mark.xdist_group(item.module.__name__))

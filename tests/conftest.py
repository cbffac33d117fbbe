"""Session set-up shared by every test module."""


def pytest_sessionstart(session):
    """Compile the numba loops (serial and threaded) before any test runs, one process at a
    time (pytest-xdist's workers start together, and numba's on-disk cache is not safe for
    two processes compiling into it at once: :func:`reference.runner.compile_loops`)."""
    from reference import fast, runner

    if fast.available():
        runner.compile_loops((1, 2))

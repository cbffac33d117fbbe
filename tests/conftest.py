"""Session set-up shared by every test module."""


def pytest_sessionstart(session):
    """Compile the numba loops (serial and threaded) before any test runs, one process at a
    time (pytest-xdist's workers start together, and numba's on-disk cache is not safe for
    two processes compiling into it at once: :func:`reference.runner.compile_loops`)."""
    from reference import fast, runner

    if fast.available():
        try:
            runner.compile_loops((1, 2))
        except Exception as exc:  # a broken solver: the tests say what broke, not pytest's INTERNALERROR
            import sys

            print(f"\nconftest: compiling the loops ahead failed ({type(exc).__name__}: {exc}); "
                  "the tests compile them as they go", file=sys.stderr)

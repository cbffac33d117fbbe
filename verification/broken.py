"""Kept for ``--adapter verification.broken:...`` as documented in the first release:
the broken variants now live in :mod:`verification.adapters.broken`."""
from verification.adapters.broken import *  # noqa: F401,F403
from verification.adapters.broken import __all__  # noqa: F401

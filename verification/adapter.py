"""Kept for adapters written against the first release: the protocol now lives in
:mod:`verification.adapters.protocol`."""
from verification.adapters.protocol import Derivatives, ReferenceCode, SPHCode, load_adapter  # noqa: F401

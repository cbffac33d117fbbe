"""Readers: other SPH codes' outputs (SWIFT, GADGET, GIZMO, PySPH, Phantom, plain
tables) into one :class:`~verification.readers.snapshots.Snapshot` in our conventions."""

"""Adapters: how another SPH code is plugged into the checks and studies.

:mod:`.protocol` defines the protocol (``derivatives``, optionally ``step``) and the
reference solver behind it; :mod:`.broken` holds deliberately broken variants, the
negative controls every check must catch; :mod:`.driver` integrates any adapter in
time with the harness's kick-drift-kick driver; :mod:`.pysph` is PySPH's adapter.

It imports the reference solver only; ``checks``, ``problems``, ``studies`` and
``commands`` may import it.
"""

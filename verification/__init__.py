"""Checks usable on any SPH code, in layers whose imports run downwards only:

1. ``output``: files written atomically, JSON, JUnit, plots (Agg), progress bars;
2. ``readers``: other codes' snapshots, one module per format;
3. ``adapters``: the adapter protocol, the harness's driver, broken variants;
4. ``checks``: errors against exact solutions, conservation, precision, verdicts'
   parts, thermodynamic consistency, symbolic, variational and property checks;
5. ``problems``: one module per standard problem, and their registry;
6. ``codes``: compiled codes run from their TOML descriptions, initial conditions;
7. ``studies``: the engines over the registry (suite, verdicts, report, check,
   converge, stress);
8. ``commands`` (one module per subcommand) and ``cli``.

Each layer may import the layers above it in this list, the reference solver
(:mod:`reference`) and the exact solutions (:mod:`analytic`); none imports a layer below
it (docs/explanation/layout.md draws the graph).
"""

"""Compiled SPH codes as first-class citizens of the suite: their initial conditions
(:mod:`.ic`), their descriptions and runs (:mod:`.external`), and the shipped
descriptions (``sphverify.toml``: the reference itself, for CI; ``swift.toml``)."""

"""The ``sphverify`` command line: one module per subcommand, each with ``add_parser(sub)``
(its help loads what it lists, nothing more) and ``run(args)``; ``args`` holds the
user-error type and the number parsers they share. Commands parse and print: the work
is in ``studies``. They may import every layer of :mod:`verification`; only ``cli``
imports them, and nothing imports ``cli``. They name no problem: their lists come from
the registries."""

"""The ``sphverify`` command line: parses arguments and dispatches to
:mod:`verification.commands`. A user mistake ends with one line on stderr and exit
status 2, never a traceback."""
from __future__ import annotations

import argparse
import importlib
import os
import re
import sys

# The solver makes no BLAS call worth a thread, yet OpenBLAS starts a pool at NumPy's
# import whose threads spin on every core: 0.07 s of CPU at each start-up, and contention
# with the solver's own threads and the suite's parallel runs. A user's setting wins.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
# NumPy asks the kernel for huge pages for every array of 4 MB or more (madvise). Where the
# kernel then compacts memory to find them at the first touch (transparent huge pages with
# defrag=madvise, as on the machine this was measured on), a new 480 MB array took 1.1-3.2 s
# to fill the first time against 0.2 s in small pages, and a whole Sedov 3-D 48^3 run spent
# 2.5-3.4 s in the kernel against 0.6 s (35.1 and 30.0 s against 28.7 and 29.6 s in all,
# interleaved); the pair loops ran no faster on huge pages. Read at NumPy's import, which
# follows; a user's setting wins.
os.environ.setdefault("NUMPY_MADVISE_HUGEPAGE", "0")

COMMANDS = ("exact", "run", "ic", "check", "converge", "conserve", "suite", "properties", "stress")


# the user-error type and the number parsers live with the commands that use them
# (verification.commands.args); re-exported here for the callers that import them from cli
from verification.commands.args import UsageError, parse_floats, parse_integer, parse_number  # noqa: E402,F401


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line and exit 2, as argparse does, but without the usage dump
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser; with ``command``, only that command's options are built in full (the
    others' help lines are enough, and ``check``'s and ``converge``'s problem options
    import the problem registry, with NumPy: not for ``sphverify --help``)."""
    parser = _Parser(prog="sphverify", description="Verification harness and reference SPH solver.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name in COMMANDS:
        module = importlib.import_module(f"verification.commands.{name}")
        if command == name or not hasattr(module, "HELP"):
            module.add_parser(sub)
        else:
            sub.add_parser(name, help=module.HELP)
    return parser


_NUMERIC = re.compile(r"^-[0-9.]")


def _join_negative_values(argv: list[str]) -> list[str]:
    """Let ``--x -0.1,0.2`` mean ``--x=-0.1,0.2`` (argparse would read -0.1,... as an option)."""
    out: list[str] = []
    for tok in argv:
        if _NUMERIC.match(tok) and out and out[-1].startswith("--") and "=" not in out[-1]:
            out[-1] = f"{out[-1]}={tok}"
        else:
            out.append(tok)
    return out


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        parser = build_parser(next((a for a in argv if a in COMMANDS), None))
    except ImportError as exc:  # a user's problem module (SPHVERIFY_PROBLEMS) that does not import
        if type(exc).__name__ != "ProblemModuleError":
            raise
        print(f"sphverify: error: {exc}", file=sys.stderr)
        return 2
    args = parser.parse_args(_join_negative_values(argv))
    try:
        return int(args.handler(args) or 0)
    except UsageError as exc:
        print(f"sphverify {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except ValueError as exc:  # the APIs raise ValueError for bad parameters
        print(f"sphverify {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a path the user gave that the system refuses (too long, no permission, full disk)
        where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
        print(f"sphverify {args.command}: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"sphverify {args.command}: interrupted", file=sys.stderr)
        return 130
    except ImportError as exc:  # a user's problem module, imported where the command first needs the registry
        if type(exc).__name__ != "ProblemModuleError":
            raise
        print(f"sphverify {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

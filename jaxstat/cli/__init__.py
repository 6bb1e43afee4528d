"""The ``jaxstat`` command: parses, calls the library, prints JSON and writes figures.

One package, one module per chapter: ``statics`` (atmosphere, hull, aero, tension, trim,
sensitivity, moment), ``tether`` (cable), ``linear`` (stability, response), ``dynamics``
(simulate, montecarlo). Each registers its subcommands; heavy dependencies (diffrax,
matplotlib) are imported inside the handlers, so ``jaxstat --help`` loads neither.

Errors are reported by type (``common.run_command``): ``InputError`` as
``jaxstat CMD: error: <flag>: <message>`` (the library's argument name mapped to the flag by
``_flags``), ``SolveError`` as ``jaxstat CMD: error: <what>: <message>``; both exit 2.
"""

from __future__ import annotations

from . import design, dynamics, linear, statics, tether
from .common import Parser, run_command

PROG = "jaxstat"


def build_parser():
    parser = Parser(prog=PROG, description="Differentiable tethered-aerostat analysis (SI units, degrees at the edges).")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for module in (statics, tether, linear, dynamics, design):
        module.register(sub)
    return parser


def main(argv=None):
    args = build_parser().parse_args(argv)
    return run_command(PROG, args.command, args.func, args)


__all__ = ["build_parser", "main"]

"""The ``deltaest`` command: ``reproduce`` the paper's section 6, ``simulate`` one scenario,
``sweep`` many, ``estimate`` over a recorded log or ``identify`` the friction from one.

    deltaest reproduce [--out DIR] [--force] [--seed N] [--duration S] [--jobs N]
                       [--no-evidence] [--no-comparison] [--no-figures]
    deltaest simulate [--scenario FILE] [--compensate M] [--trajectory K] [--duration S]
                      [--seed N] [--velocity-noise-var V] [--accel-noise-var V]
                      [--set section.key=value ...] [--out DIR] [--force] [--no-figures]
    deltaest sweep SPEC.toml --out DIR [--workers N | --scheduler ADDRESS] [--no-figures]
                   [--no-progress]
    deltaest estimate LOG [--robot ROBOT.toml] [--set section.key=value ...] [--map A=B ...]
                      [--estimators LIST] [log options] [--out DIR] [--force] [--no-figures]
    deltaest identify LOG [--robot ROBOT.toml] [--estimator amb|akf] [log options] [--out DIR]
    deltaest --version

One module per command (:mod:`.reproduce`, :mod:`.simulate`, :mod:`.sweep`, :mod:`.estimate`,
:mod:`.identify`), each with ``add_arguments`` and
a thin ``run``; what they share is in :mod:`.utils`. Bad options, scenarios or output
directories print one line naming the problem and exit with status 2.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from .. import __version__
from . import estimate, identify, reproduce, simulate, sweep, utils

COMMANDS = {
    "reproduce": reproduce,
    "simulate": simulate,
    "sweep": sweep,
    "estimate": estimate,
    "identify": identify,
}


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``deltaest`` command."""
    parser = utils.Parser(
        prog=utils.PROG,
        description="Disturbance estimation and compensation for Delta "
        "robots (AKF, LFDM, AMB): reproduce the paper's experiments or run one.",
    )
    parser.add_argument("--version", action="version", version=f"{utils.PROG} {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, module in COMMANDS.items():
        command = sub.add_parser(name, help=module.HELP, description=module.DESCRIPTION)
        module.add_arguments(command)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``deltaest`` command; returns the exit status: 0, or 2 after one line on stderr
    for a bad option, scenario, value or output directory, a run that cannot be done or a
    failed write."""
    try:
        args = build_parser().parse_args(argv)
    except utils.CliError as exc:
        return utils.fail(str(exc))
    except SystemExit as exc:  # --help, --version
        return int(exc.code or 0)
    if args.command is None:
        return utils.fail("no command given; use one of " + ", ".join(COMMANDS) + " (see --help)")
    try:
        return COMMANDS[args.command].run(args)
    except utils.CliError as exc:
        return utils.fail(str(exc))
    except (ValueError, TypeError, OSError, MemoryError) as exc:
        return utils.fail(utils.one_line(exc))

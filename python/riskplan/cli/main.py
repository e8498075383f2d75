"""`riskplan` entry point: one sub-command per module in this package.

User mistakes (a bad file, a bad option, a value the C++ core refuses) print
one line, ``error: ...``, and exit with status 2; no traceback. Anything
else is a bug of riskplan's: one line, ``internal error: ...``, exit 1, and
the traceback only with ``--debug``.
"""

from __future__ import annotations

import argparse
import sys

from riskplan.errors import RiskplanError


def build_parser() -> argparse.ArgumentParser:
    from riskplan.cli import drive_cmds, dynamics_cmds, experiment_cmds, perceive_cmds, plan_cmds, scenario_cmds

    parser = argparse.ArgumentParser(prog="riskplan", description="Risk-aware kinodynamic planning for rovers.")
    parser.add_argument("--debug", action="store_true", help="show the traceback of an internal error")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    scenario_cmds.register(sub)
    dynamics_cmds.register(sub)
    plan_cmds.register(sub)
    perceive_cmds.register(sub)
    drive_cmds.register(sub)
    experiment_cmds.register(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except ValueError as e:  # RiskplanError, and the C++ core's std::invalid_argument (bad input by contract)
        if args.debug and not isinstance(e, RiskplanError):
            raise
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except Exception as e:  # noqa: BLE001 - the one place that turns a bug into one line
        if args.debug:
            raise
        print(f"internal error: {type(e).__name__}: {e} (rerun with --debug for the traceback)", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())

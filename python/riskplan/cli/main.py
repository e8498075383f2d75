"""`riskplan` entry point: one sub-command per module in this package.

User mistakes (a bad file, a bad option) print one line, ``error: ...``, and
exit with status 2; no traceback.
"""

from __future__ import annotations

import argparse
import sys

from riskplan.errors import RiskplanError


def build_parser() -> argparse.ArgumentParser:
    from riskplan.cli import dynamics_cmds, experiment_cmds, perceive_cmds, plan_cmds, scenario_cmds

    parser = argparse.ArgumentParser(prog="riskplan", description="Risk-aware kinodynamic planning for rovers.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    scenario_cmds.register(sub)
    dynamics_cmds.register(sub)
    plan_cmds.register(sub)
    perceive_cmds.register(sub)
    experiment_cmds.register(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except RiskplanError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())

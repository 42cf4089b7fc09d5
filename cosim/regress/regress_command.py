"""``cosim regress``: the CLI verb (registered in the ``cosim.commands`` entry-point group)."""
from __future__ import annotations

import sys

from cosim.core.errors import InputError
from cosim.core.settings import printable
from cosim.regress.suite_runner import EXIT_BAD_INPUT, run_suite


def add_cli(subparsers) -> None:
    p = subparsers.add_parser("regress", help="run a regression suite against stored references")
    p.add_argument("suite", help="suite TOML file ([defaults] and [[case]] tables)")
    p.add_argument("--out", help="results directory (default results/regress/<suite name>)")
    p.add_argument("--update", action="store_true",
                   help="write failing or new cases' results as their references (after printing what changes)")
    p.add_argument("--junit", metavar="FILE", help="also write JUnit XML for CI systems")
    p.add_argument("--case", action="extend", nargs="+", metavar="NAME", help="run only these cases")
    p.add_argument("--jobs", type=int, default=None, metavar="N",
                   help="parallel worker processes (default: cores, at most the number of cases)")
    p.add_argument("--no-plots", action="store_true", help="no PNG of failing signals")
    p.set_defaults(func=run_cli)


def run_cli(args) -> int:
    """``cosim regress``: 0 all cases pass, 1 a case failed, 2 a bad suite file (one line)."""
    try:
        result = run_suite(args.suite, args.out, update=args.update, junit=args.junit, only=args.case,
                           jobs=args.jobs, plots=not args.no_plots)
    except InputError as exc:
        print(f"cosim regress: error: {printable(str(exc))}", file=sys.stderr)
        return EXIT_BAD_INPUT
    return result.exit_code

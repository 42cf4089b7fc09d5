"""The ``cosim`` command.

  cosim run FILE [--out DIR] [--set key.path=value ...] [--quiet] [--no-plots] [--force] [--report]
  cosim sweep FILE [--out DIR] [--scheduler ADDRESS] [--workers N] [--set ...] [--report]
              [--tls-ca-file PEM --tls-cert PEM --tls-key PEM]
  cosim inspect FILE.fmu
  cosim report DIR [--out FILE]   (a run's or a sweep's self-contained HTML page; also --report)
  cosim build-fmus
  cosim VERB ...              (verbs of installed packages, cosim.commands: aero-tables, wrap, ...)
  cosim regress SUITE ...     (scripted regression against stored references)

  cosim --version
  cosim                       (no command: the usage and the commands on stderr, exit code 2)

Exit codes: 0 success; 1 a simulation failed (component, time and reason printed; rows kept);
2 bad input (scenario, FMU path, variable names, values, a results directory in use or not
empty), one line, no traceback -- also a command line without a command; 130 / 143 interrupted
by SIGINT / SIGTERM (rows and metrics kept); 141 (128 + SIGPIPE, as for any Unix tool) when the
reader of stdout went away (``cosim inspect X | head``), without a traceback.
"""
from __future__ import annotations

import argparse
import logging
import os
import sys
from pathlib import Path

from cosim.commands.catalog import describe, print_list
from cosim.core import registry
from cosim.core.errors import CosimError
from cosim.core.extras import missing_extra
from cosim.core.interrupts import ending_after_interrupt
from cosim.core.progress import announcing
from cosim.core.settings import printable

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2
EXIT_PIPE_CLOSED = 141  # 128 + SIGPIPE: what a shell reports for a tool whose reader went away
log = logging.getLogger("cosim")


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's own errors: one line, exit code 2
        self.exit(EXIT_BAD_INPUT, f"cosim: error: {message}\n")


class _Version(argparse.Action):
    """``--version``: ``cosim <package version>`` on stdout, exit 0 (looked up only if asked)."""

    def __init__(self, option_strings, dest, **kwargs):
        super().__init__(option_strings, dest, nargs=0, help="print the version and exit")

    def __call__(self, parser, namespace, values, option_string=None):
        from cosim.run.scenario_runner import package_version  # lazy: pulls pyarrow, numpy

        print(f"cosim {package_version()}")
        parser.exit(EXIT_OK)


def _overrides(args) -> list[str]:
    """``--set`` values, plus ``--yes``: go on with a very large run (``output.allow_large``)."""
    return (args.set or []) + (["output.allow_large=true"] if args.yes else [])


def cmd_run(args) -> int:
    from cosim.run.scenario_runner import run_scenario  # lazy: pulls pyarrow, numpy

    with announcing(not args.quiet):
        result = run_scenario(args.file, args.out, _overrides(args), quiet=args.quiet,
                              plots=False if args.no_plots else None, force=args.force)
    if args.report:
        _write_report(result.out_dir, args.quiet)
    if result.metrics.get("interrupted"):
        print(f"cosim: {result.error}; results in {result.out_dir}", file=sys.stderr)
        return result.exit_code
    if result.error:
        print(f"cosim: simulation failed: {printable(result.error)}; results up to the failure "
              f"are in {result.out_dir}", file=sys.stderr)  # one line
        return result.exit_code
    if result.metrics.get("terminated"):  # an FMU ended the run: a normal end, said once
        print(f"cosim: {result.metrics['terminated']}", file=sys.stderr)
    if not args.quiet:
        m = result.metrics
        rtf = m.get("real_time_factor")
        extra = f", real-time factor {rtf:.3g}" if isinstance(rtf, float) else ""
        print(f"cosim: {m.get('scenario')} done in {m.get('wall_time_s', 0):.2f} s{extra}; results in {result.out_dir}")
    return EXIT_OK


def cmd_sweep(args) -> int:
    from cosim.sweep.parameter_sweep import run_sweep  # lazy: pulls numpy

    tls = {"ca_file": args.tls_ca_file, "cert": args.tls_cert, "key": args.tls_key}
    with announcing(not args.quiet):
        summary = run_sweep(args.file, args.out, _overrides(args), scheduler=args.scheduler,
                            workers=args.workers, quiet=args.quiet, tls=tls)
    if not args.quiet:
        print(f"cosim: {summary.n_runs} runs, {summary.n_failed} failed, in {summary.wall_time_s:.1f} s; "
              f"table in {summary.table}")
    if args.report:
        _write_report(summary.out_dir, args.quiet)
    return EXIT_FAILED if summary.n_failed else EXIT_OK


def _write_report(directory: Path, quiet: bool) -> None:
    """``--report``: the results directory's HTML page (``cosim.report``), said unless quiet."""
    from cosim.report.html_report import write_report  # lazy: pulls numpy

    page = write_report(directory)
    if not quiet:
        print(f"cosim: report in {page}")


def cmd_inspect(args) -> int:
    from cosim.fmi.inspect import inspect_fmu  # lazy: pulls fmpy, numpy

    return inspect_fmu(Path(args.file), sys.stdout)


def cmd_build_fmus(args) -> int:
    import inspect

    fmi = {} if args.fmi == "2" else {"fmi": int(args.fmi)}
    for name in registry.names("plant"):
        build = registry.lookup("plant", name)
        takes = inspect.signature(build).parameters
        if fmi and "fmi" not in takes:
            print(f"{name}: no FMI {args.fmi} FMU (this plant's FMU is FMI 2.0)")
        elif args.kind == "default":
            print(f"{name}: {build(**fmi)}")
        elif "kind" in takes:
            print(f"{name}: {build(kind=args.kind, **fmi)}")
        else:
            print(f"{name}: no {args.kind} FMU (this plant has one kind)")
    return EXIT_OK


def cmd_list(args) -> int:
    return print_list(sys.stdout)


def cmd_describe(args) -> int:
    from cosim.scenario.scenario_file import parse_override  # lazy: pulls numpy

    settings = dict(parse_override(text) for text in (args.set or []))
    return describe(args.name, settings, sys.stdout)


#: the verbs defined here (a command line with one of them loads no plug-in command module)
BUILT_IN = ("run", "sweep", "inspect", "list", "describe", "build-fmus")


def _add_run(sub) -> None:
    r = sub.add_parser("run", help="run one scenario file")
    r.add_argument("file")
    r.add_argument("--out", help="results directory (default results/<scenario name>)")
    r.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a scenario key, e.g. simulation.stop_time=5")
    r.add_argument("--quiet", action="store_true", help="no progress bar or summary line")
    r.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    r.add_argument("--yes", action="store_true", help="go on with a very large run (no size check)")
    r.add_argument("--force", action="store_true",
                   help="replace an earlier run in the results directory (its results and plots are deleted first)")
    r.add_argument("--report", action="store_true", help="also write report.html (cosim report)")
    r.set_defaults(func=cmd_run)


def _add_sweep(sub) -> None:
    s = sub.add_parser("sweep", help="run a scenario's [sweep] on a Dask cluster")
    s.add_argument("file")
    s.add_argument("--out", help="sweep directory (default results/<scenario name>_sweep)")
    s.add_argument("--scheduler", help="address of a dask.distributed scheduler (default: a local cluster)")
    s.add_argument("--workers", type=int, default=None, help="local cluster workers (default: number of cores)")
    s.add_argument("--tls-ca-file", metavar="PEM", help="tls:// scheduler: the CA of the cluster's certificates")
    s.add_argument("--tls-cert", metavar="PEM", help="tls:// scheduler: this client's certificate")
    s.add_argument("--tls-key", metavar="PEM", help="tls:// scheduler: this client's private key")
    s.add_argument("--set", action="append", metavar="KEY=VALUE")
    s.add_argument("--quiet", action="store_true")
    s.add_argument("--yes", action="store_true", help="go on with very large runs (no size check)")
    s.add_argument("--report", action="store_true",
                   help="also write report.html for the sweep and each run (cosim report)")
    s.set_defaults(func=cmd_sweep)


def _add_catalog_verbs(sub) -> None:
    """inspect, list, describe, report and build-fmus (in the order of ``cosim --help``)."""
    i = sub.add_parser("inspect", help="list an FMU's variables")
    i.add_argument("file")
    i.set_defaults(func=cmd_inspect)

    ls = sub.add_parser("list", help="the registered plants, controllers, sources, reduced models and procedures")
    ls.set_defaults(func=cmd_list)

    d = sub.add_parser("describe", help="one entry's inputs, outputs (with units) and settings")
    d.add_argument("name", help="a name from `cosim list`")
    d.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="a setting of the entry (TOML value), e.g. model=pendulum or 'q=[1, 2]'")
    d.set_defaults(func=cmd_describe)

    from cosim.report.html_report import add_cli as add_report  # lazy: pulls numpy

    add_report(sub)

    b = sub.add_parser("build-fmus", help="build (or find in the cache) every bundled plant FMU")
    b.add_argument("--kind", choices=("default", "c", "python"), default="default",
                   help="c: the compiled (C) FMUs, python: the pythonfmu FMUs, default: the ones "
                        "scenarios use (compiled where there is one and a C compiler)")
    b.add_argument("--fmi", choices=("2", "3"), default="2",
                   help="FMI version: 3 builds the compiled FMI 3.0 FMUs (with --kind c or default)")
    b.set_defaults(func=cmd_build_fmus)


def build_parser(plugins: bool = True) -> argparse.ArgumentParser:
    """The ``cosim`` parser; ``plugins`` False: the built-in verbs only (``BUILT_IN``)."""
    p = _Parser(prog="cosim", description="FMI co-simulation with neural adaptive model predictive control")
    p.add_argument("--version", action=_Version)
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    _add_run(sub)
    _add_sweep(sub)
    _add_catalog_verbs(sub)
    if not plugins:
        return p

    for verb in registry.names("command"):  # verbs added by packages (entry points cosim.commands)
        try:
            registry.lookup("command", verb).add_cli(sub)
        except registry.UnknownNameError as exc:  # a broken plug-in must not take the CLI down
            log.warning("%s", exc)
    return p


def configure() -> None:
    """The process-wide choices of the command line, made once here: log messages of the "cosim"
    logger on stderr ("cosim: ..."), and a non-interactive plot backend unless MPLBACKEND says
    otherwise."""
    os.environ.setdefault("MPLBACKEND", "Agg")
    logger = logging.getLogger("cosim")
    if not logger.handlers:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("cosim: %(message)s"))
        logger.addHandler(handler)
        logger.setLevel(logging.INFO)
        logger.propagate = False


def main(argv: list[str] | None = None) -> int:
    """Run the command line; the exit code comes from the error's type (``exit_code``)."""
    configure()
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(plugins=not argv or argv[0] not in BUILT_IN)
    if not argv:  # a command line without a command: what there is to run, as a usage error
        parser.print_help(sys.stderr)
        return EXIT_BAD_INPUT
    args = parser.parse_args(argv)

    try:
        with ending_after_interrupt():  # a second Ctrl-C after a run's first: exit 130 at once
            code = int(args.func(args) or 0)
        sys.stdout.flush()  # a closed pipe shows here, not in the interpreter's final flush
        return code
    except CosimError as exc:
        kind = "error" if exc.exit_code == EXIT_BAD_INPUT else "failed"
        print(f"cosim: {kind}: {printable(str(exc))}", file=sys.stderr)  # one line, whatever the input held
        return exc.exit_code
    except ModuleNotFoundError as exc:  # an optional engine that is not installed: its extra

        line = missing_extra(exc)
        if line is None:
            raise
        print(f"cosim: error: {line}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:  # outside a run's steps (loading, building FMUs): no rows to keep
        print("cosim: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return _reader_gone()


def _reader_gone() -> int:
    """stdout's reader closed the pipe: point stdout at /dev/null so that the interpreter's final
    flush cannot fail again (the recipe of the Python docs, "Note on SIGPIPE"); 128 + SIGPIPE."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    return EXIT_PIPE_CLOSED


if __name__ == "__main__":
    sys.exit(main())

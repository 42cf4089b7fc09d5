"""``cosim export-ssp scenario.toml --out system.ssp``: the FMU part of a scenario as an SSP."""
from __future__ import annotations

import sys


def add_cli(subparsers) -> None:
    """The ``export-ssp`` sub-command."""
    from cosim.export.controller_fmu import add_scenario_arguments  # lazy: pulls numpy

    p = subparsers.add_parser(
        "export-ssp", help="write a scenario's FMUs, connections and parameters as an SSP 1.0 file",
        description="Write the FMU components of a scenario, their connections (with linear "
                    "transformations) and parameters as an SSP 1.0 archive; controllers and "
                    "sources (Python components) are left out and listed.")
    add_scenario_arguments(p)
    p.add_argument("--out", required=True, help="the .ssp file to write")
    p.add_argument("--with-controllers", action="store_true",
                   help="also package the controllers and sources as FMUs (cosim export-fmu) so "
                        "that the closed loop runs in other SSP tools")
    p.set_defaults(func=run_cli)


def run_cli(args) -> int:
    """Export; print what was written and what an SSP cannot hold."""
    from cosim.ssp.writer import write_ssp  # lazy: pulls numpy

    s = write_ssp(args.file, args.out, args.set or [], controllers=args.with_controllers)
    print(f"cosim: wrote {s.path} ({len(s.components)} FMU(s): {', '.join(s.components)}; "
          f"{s.connections} connection(s))")
    if s.left_out:
        print(f"cosim: left out: {'; '.join(s.left_out)}", file=sys.stderr)
    return 0

"""``cosim wind-field OUT.npz``: write an IEC full-field turbulence file for the turbine plants.

    cosim wind-field field.npz --mean-speed 18 --seed 1 [--class A] [--duration 120] [--dt 0.05]
        [--points 13] [--half-width 65] [--hub-height 90] [--alpha 0.2] [--components u]

The file (``cosim.models.turbine.turbulence_field``) goes to the plant's ``wind_field_file`` and to
the ``wind_turbulence`` source's ``field_file`` (with ``model = "full_field"``).  Prints the path.
Bad input: one line on stderr, exit code 2.
"""
from __future__ import annotations

from .turbulence_field import generate_field

#: option -> (type, default, help); --mean-speed is required
OPTIONS = {
    "--mean-speed": (float, None, "hub-height mean, m/s (required)"),
    "--seed": (int, 0, "seed of the random phases"),
    "--class": (str, "A", "IEC turbulence class: A+, A, B or C"),
    "--duration": (float, 120.0, "s (the field is periodic)"),
    "--dt": (float, 0.05, "s"),
    "--points": (int, 13, "grid points per axis (odd)"),
    "--half-width": (float, 65.0, "m around the hub"),
    "--hub-height": (float, 90.0, "m"),
    "--alpha": (float, 0.2, "shear exponent"),
}


def add_cli(subparsers) -> None:
    """Add the ``wind-field`` sub-command to an argparse sub-parsers object."""
    p = subparsers.add_parser(
        "wind-field", help="write an IEC full-field turbulence file (pyconturb) for the turbines",
        description="IEC 61400-1 ed. 3 NTM turbulence box (Kaimal spectrum, IEC coherence, "
                    "power-law shear) on a y-z grid over the rotor, as a .npz field file.")
    p.add_argument("out", help="output .npz file")
    for flag, (kind, default, text) in OPTIONS.items():
        p.add_argument(flag, type=kind, default=default, required=default is None, help=text,
                       dest="turbulence_class" if flag == "--class" else None)
    p.add_argument("--components", choices=("u", "uvw"), default="u",
                   help="u (what the plants use) or uvw (v, w: 3x the cost)")
    p.set_defaults(func=run_cli)


def run_cli(args) -> int:
    """Generate and write the field; print its path.  Exit code 0 or 2."""
    import sys

    try:
        box = generate_field(args.mean_speed, args.turbulence_class, seed=args.seed,
                             duration=args.duration, dt=args.dt, hub_height=args.hub_height,
                             half_width=args.half_width, n_points=args.points, alpha=args.alpha,
                             components=args.components)
    except ValueError as exc:
        print(f"cosim wind-field: error: {exc}", file=sys.stderr)
        return 2
    print(box.save(args.out))
    return 0

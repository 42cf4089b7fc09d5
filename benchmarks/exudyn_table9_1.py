"""The exudyn NREL 5-MW against all 13 rows of Jonkman et al. 2009 (NREL/TP-500-38060) Table 9-1
"Full-System Natural Frequencies in Hz" (parked rotor, high-speed-shaft brake engaged, blades at
0 deg pitch; rows and sources in models/turbine/data/nrel5mw_table9_1.txt), modes classified by
shape (``cosim.models.turbine.mode_shapes``), blade torsion as a degree of freedom and its first
frequency in a 14th row (against the clamped blade's; Table 9-1 has none).

Run: ``python benchmarks/exudyn_table9_1.py [--json] [--segments NB NT] [--no-torsion]``
(default: the plant's own discretisation ``flexible_modes.TABLE_SEGMENTS``, 8 blade / 10 tower RFEM
segments, the default of ``FlexSettings``; ``--no-torsion``: without the blade torsion hinges, as
the plant runs by default, and without the 14th row).  ``--json`` prints one JSON list of objects
with mode, reference_hz (FAST), computed_hz, shape (and key, adams_hz, rel_diff); without it a
text table.
"""
from __future__ import annotations

import argparse
import json

from cosim.models.turbine.flexible_modes import TABLE_SEGMENTS, table_9_1


def main(argv=None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="one JSON list on stdout")
    ap.add_argument("--segments", nargs=2, type=int, default=list(TABLE_SEGMENTS),
                    metavar=("NB", "NT"), help="RFEM segments per blade and of the tower")
    ap.add_argument("--no-torsion", action="store_true",
                    help="no blade torsion hinges (the plant's default) and no torsion row")
    a = ap.parse_args(argv)
    rows = table_9_1(*a.segments, torsion=not a.no_torsion)
    if a.json:
        print(json.dumps(rows))
    else:
        print(f"{'Table 9-1 row':40s} {'FAST':>7s} {'exudyn':>7s} {'diff':>7s}  shape")
        for r in rows:
            print(f"{r['mode']:40s} {r['reference_hz']:7.4f} {r['computed_hz']:7.4f} "
                  f"{r['rel_diff']:+7.1%}  {r['shape']}")
    return rows


if __name__ == "__main__":
    main()

"""Aerodynamic look-up tables (Cp, Ct vs pitch and tip-speed ratio) from any turbine FMU.

``generate_tables(fmu_path, out_file, pitch_grid_deg, tsr_grid, wind_speed, ...)`` drives a turbine
FMU (a bundled plant or any external FMI 2.0 Co-Simulation FMU) through every (pitch, TSR) point
of a grid in steady wind with the rotor speed held at Omega = TSR V / R: for each point the FMU
is reset and initialised with the pitch and rotor speed, stepped for ``settle_time`` and then for
``average_time`` while aero torque and thrust are averaged; Cp = Q Omega / (0.5 rho pi R^2 V^3),
Ct = T / (0.5 rho pi R^2 V^2), Cq = Cp / TSR.  The file is written in ROSCO's ``Cp_Ct_Cq`` text
format (rows TSR, columns pitch) with a header naming the FMU, date, wind speed, grid and settings;
``cosim.models.turbine.reduced.reduced_model(table_file=...)`` reads it.

Variable names come from ``variable_map`` (logical name -> FMU variable name); the logical names
are ``wind_speed, pitch_command, pitch_0, rotor_speed_0, hold_rotor_speed, aero_torque, thrust``
(``pitch_0`` optional) plus optional ``rotor_radius`` / ``air_density`` variables whose start
values are used when ``rotor_radius`` / ``air_density`` are not given.  The FMU must be able to hold its rotor
speed (a flag and a speed parameter); ``start_values`` sets further parameters (e.g. to switch off
shear).  Each grid point is a run of the FMU through ``cosim.fmi.FMUComponent`` and
``cosim.master.execution.Execution``, the same component and master as ``cosim run``.

``table_differences(a, b, pitch_range, tsr_range)``: the largest Cp/Ct differences of two tables on
their common grid points (and where).

CLI: ``add_cli(subparsers)`` adds ``aero-tables``; ``run_cli(args)`` runs it (exit 0 ok, 2 bad
input, 1 simulation failure); ``--compare TABLE`` prints ``table_differences(TABLE, written)``.
"""
from __future__ import annotations

import datetime as _dt
import math
from pathlib import Path

import numpy as np

from cosim.core import registry
from cosim.core.errors import InputError

DEFAULT_VARIABLE_MAP = {
    "wind_speed": "wind_speed",
    "pitch_command": "pitch_command",
    "pitch_0": "pitch_0",
    "rotor_speed_0": "rotor_speed_0",
    "hold_rotor_speed": "hold_rotor_speed",
    "aero_torque": "aero_torque",
    "thrust": "thrust",
    "rotor_radius": "rotor_radius",
    "air_density": "air_density",
}
_REQUIRED = ("wind_speed", "pitch_command", "rotor_speed_0", "hold_rotor_speed", "aero_torque",
             "thrust")


class AeroTableError(InputError):
    """Bad input to the table generator (unknown FMU, missing variable, bad grid)."""


def resolve_fmu(fmu: str | Path) -> Path:
    """An FMU path, or the name of a bundled plant (``cosim.plants`` entry point) -> FMU path."""
    path = Path(fmu)
    if path.suffix.lower() == ".fmu" or path.exists():
        if not path.is_file():
            raise AeroTableError(f"FMU file not found: {path}")
        return path

    try:
        build = registry.lookup("plant", str(fmu))
    except registry.UnknownNameError:
        raise AeroTableError(f"'{fmu}' is neither an FMU file nor a bundled plant "
                             f"(known: {', '.join(registry.names('plant'))})") from None
    return Path(build())


class _Average:
    """Master observer: mean of the named outputs of ``component`` over the rows after t_from (s)."""

    def __init__(self, component: str, names: tuple[str, ...], t_from: float):
        self.component, self.names, self.t_from = component, names, t_from
        self.sum, self.n = np.zeros(len(names)), 0

    def start(self, master) -> None:
        pass

    def record(self, t: float, row: dict[str, dict[str, float]]) -> None:
        if t > self.t_from:
            self.sum += [row[self.component][k] for k in self.names]
            self.n += 1

    def finish(self, master, summary) -> None:
        pass

    def mean(self) -> np.ndarray:
        return self.sum / max(self.n, 1)


def _check_grids(pitch_grid, tsr_grid, wind_speed, settle_time, average_time, step) -> None:
    for name, g in (("pitch", pitch_grid), ("tsr", tsr_grid)):
        if g.size < 2 or np.any(np.diff(g) <= 0):
            raise AeroTableError(f"{name} grid must have >= 2 strictly increasing values, got {g}")
    if not wind_speed > 0:
        raise AeroTableError(f"wind speed must be > 0, got {wind_speed}")
    if settle_time < 0 or average_time <= 0 or step <= 0:
        raise AeroTableError("settle_time >= 0, average_time > 0 and step > 0 are required")
    if np.any(tsr_grid <= 0):
        raise AeroTableError("TSR values must be > 0")


def _variables(fmu_path: Path, vmap: dict, start_values: dict):
    """(model description, name -> variable) of the FMU, checked against the variable map."""
    from cosim.fmi import FMUInputError, read_description  # lazy: pulls fmpy

    try:
        md = read_description(fmu_path)
    except FMUInputError as exc:
        raise AeroTableError(str(exc)) from None
    if md.coSimulation is None:
        raise AeroTableError(f"{fmu_path.name}: not a Co-Simulation FMU")
    vars_ = {v.name: v for v in md.modelVariables}
    for key in _REQUIRED:
        if vmap[key] not in vars_:
            raise AeroTableError(f"{fmu_path.name}: no variable '{vmap[key]}' (for '{key}'); "
                                 f"pass variable_map={{'{key}': '<name>'}}")
    for name in start_values:
        if name not in vars_:
            raise AeroTableError(f"{fmu_path.name}: no variable '{name}' (in start_values)")
    return md, vars_


def _rotor_constants(fmu_path, vars_, vmap, start_values, rotor_radius, air_density):
    """(R m, rho kg/m^3): given, else the start values of the FMU's variables of those names
    (rho: a start value set in start_values first; 1.225 when unknown)."""
    def start(key):
        v = vars_.get(vmap.get(key, ""))
        return None if v is None or v.start is None else float(v.start)

    R = rotor_radius if rotor_radius is not None else start("rotor_radius")
    rho = air_density if air_density is not None else start("air_density")
    if vmap["air_density"] in start_values and air_density is None:
        rho = float(start_values[vmap["air_density"]])
    if R is None:
        raise AeroTableError(f"{fmu_path.name}: rotor radius unknown (no start value of "
                             f"'{vmap['rotor_radius']}'); pass rotor_radius")
    return R, (1.225 if rho is None else rho)


def steady_loads(fmu_path: Path, values: dict, inputs: dict, vmap: dict, settle_time: float,
                 average_time: float, step: float) -> tuple[float, float]:
    """Mean (aero torque N m, thrust N) of one FMU run: parameters ``values`` and ``inputs``
    (held) set before initialisation, stepped by ``cosim.master.execution.Execution`` for settle + average time, the
    mean taken over the averaging rows.  RuntimeError if the run fails or the loads are not
    finite."""
    from cosim.fmi import FMUComponent  # lazy: pulls fmpy
    from cosim.master.execution import Execution as Master  # lazy: pulls pyarrow

    n_settle = int(round(settle_time / step))
    n_avg = max(1, int(round(average_time / step)))
    plant = FMUComponent("plant", fmu_path, parameters=values)
    plant.set_inputs(inputs)
    avg = _Average("plant", (vmap["aero_torque"], vmap["thrust"]), (n_settle + 0.5) * step)
    summary = Master({"plant": plant}, [], step, (n_settle + n_avg) * step,
                     observers=[avg]).run()
    if summary.error is not None:
        raise RuntimeError(str(summary.error))
    torque, thrust = avg.mean()
    if not (math.isfinite(torque) and math.isfinite(thrust)):
        raise RuntimeError(f"{fmu_path.name}: non-finite loads")
    return float(torque), float(thrust)


def generate_tables(fmu_path, out_file, pitch_grid_deg, tsr_grid, wind_speed, variable_map=None,
                    settle_time: float = 5.0, average_time: float = 5.0, step: float = 0.05,
                    rotor_radius: float | None = None, air_density: float | None = None,
                    start_values: dict | None = None, notes=(), progress=None) -> Path:
    """Generate the Cp/Ct table of a turbine FMU; return the path of the written file.

    pitch_grid_deg (deg), tsr_grid (-): strictly increasing grids; wind_speed (m/s) steady hub
    wind; settle_time / average_time (s); step (s) communication step; rotor_radius (m) and
    air_density (kg/m^3) default to the start values of the FMU's variables of those names
    (``variable_map``); start_values: extra FMU variable name -> value set before
    initialisation at every point; notes: extra header lines (e.g. data attribution);
    progress: optional callable(done, total).  Every grid point is one run of the FMU through
    the same component and master as ``cosim run`` (``steady_loads``).
    """
    pitch_grid = np.asarray(pitch_grid_deg, dtype=float).ravel()
    tsr_grid = np.asarray(tsr_grid, dtype=float).ravel()
    _check_grids(pitch_grid, tsr_grid, wind_speed, settle_time, average_time, step)
    fmu_path = resolve_fmu(fmu_path)
    vmap = {**DEFAULT_VARIABLE_MAP, **(variable_map or {})}
    start_values = dict(start_values or {})
    md, vars_ = _variables(fmu_path, vmap, start_values)
    R, rho = _rotor_constants(fmu_path, vars_, vmap, start_values, rotor_radius, air_density)
    q_dyn = 0.5 * rho * math.pi * R ** 2 * wind_speed ** 2
    cp = np.zeros((tsr_grid.size, pitch_grid.size))
    ct = np.zeros_like(cp)
    for j, pitch_deg in enumerate(pitch_grid):
        for i, tsr in enumerate(tsr_grid):
            omega, pitch = tsr * wind_speed / R, math.radians(pitch_deg)
            values = {**start_values, vmap["hold_rotor_speed"]: 1.0, vmap["rotor_speed_0"]: omega}
            if vmap.get("pitch_0") in vars_:
                values[vmap["pitch_0"]] = pitch
            inputs = {vmap["wind_speed"]: wind_speed, vmap["pitch_command"]: pitch}
            try:
                torque, thrust = steady_loads(fmu_path, values, inputs, vmap, settle_time,
                                              average_time, step)
            except RuntimeError as exc:
                raise RuntimeError(f"pitch {pitch_deg} deg, TSR {tsr}: {exc}") from None
            cp[i, j] = torque * omega / (q_dyn * wind_speed)
            ct[i, j] = thrust / q_dyn
            if progress:
                progress(j * tsr_grid.size + i + 1, cp.size)
    header = _header(fmu_path, md, wind_speed, R, rho, pitch_grid, tsr_grid, settle_time,
                     average_time, step, start_values) + [str(n) for n in notes]
    return write_table(out_file, pitch_grid, tsr_grid, cp, ct, cp / tsr_grid[:, None],
                       wind_speed=wind_speed, header=header)


def _header(fmu_path, md, wind_speed, R, rho, pitch_grid, tsr_grid, settle_time, average_time,
            step, start_values) -> list[str]:
    return [
        "----- Rotor performance tables (Cp, Ct, Cq) generated by "
        "cosim.controllers.turbine.aero_tables -----",
        f"FMU: {fmu_path.name} (model '{md.modelName}', generated by {md.generationTool})",
        f"date (UTC): {_dt.datetime.now(_dt.timezone.utc).strftime('%Y-%m-%d %H:%M:%S')}",
        f"steady wind speed {wind_speed} m/s, rotor speed held at TSR V / R, R = {R} m, "
        f"rho = {rho} kg/m^3",
        f"pitch grid {pitch_grid[0]}..{pitch_grid[-1]} deg ({pitch_grid.size}), TSR grid "
        f"{tsr_grid[0]}..{tsr_grid[-1]} ({tsr_grid.size})",
        f"settle {settle_time} s, average {average_time} s, step {step} s, start values "
        f"{start_values}",
    ]


def write_table(path, pitch_deg, tsr, cp, ct, cq=None, wind_speed=np.nan, header=()) -> Path:
    """Write a table in ROSCO's Cp_Ct_Cq text format (rows TSR, columns pitch)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fmt = lambda row: "   ".join(f"{v:.6f}" for v in row)
    lines = [f"# {h.lstrip('# ')}" for h in header]
    lines += ["", f"# Pitch angle vector, {len(pitch_deg)} entries - x axis (matrix columns) (deg)",
              fmt(pitch_deg), f"# TSR vector, {len(tsr)} entries - y axis (matrix rows) (-)",
              fmt(tsr), "# Wind speed vector - z axis (m/s)", f"{wind_speed:.4f}", ""]
    for title, tab in (("# Power coefficient", cp), ("#  Thrust coefficient", ct),
                       ("# Torque coefficient", cq)):
        if tab is None:
            continue
        lines += [title, ""] + [fmt(row) for row in np.asarray(tab)] + [""]
    path.write_text("\n".join(lines) + "\n")
    return path


def table_differences(file_a, file_b, pitch_range=None, tsr_range=None) -> dict:
    """Largest differences between two Cp/Ct tables on their common (pitch, TSR) grid points.

    pitch_range (deg) / tsr_range: optional (lo, hi) windows of the points compared.  Returns
    {key: dict(max_diff, pitch_deg, tsr, a, b, rms)} for key 'cp' and 'ct' (b - a at the point of
    the largest |b - a|, the values there, and the RMS of b - a over the points), plus 'points'
    (how many were compared).  AeroTableError when the grids share fewer than one point."""
    from cosim.models.turbine.reduced import read_table  # lazy: pulls casadi

    ta, tb = read_table(file_a), read_table(file_b)
    keep = {}
    for axis, rng in (("pitch_deg", pitch_range), ("tsr", tsr_range)):
        common = np.intersect1d(np.round(ta[axis], 9), np.round(tb[axis], 9))
        if rng is not None:
            common = common[(common >= rng[0] - 1e-9) & (common <= rng[1] + 1e-9)]
        if common.size == 0:
            raise AeroTableError(f"the tables share no {axis} value in the window {rng}")
        keep[axis] = common
    ia = np.ix_([int(np.argmin(abs(ta["tsr"] - v))) for v in keep["tsr"]],
                [int(np.argmin(abs(ta["pitch_deg"] - v))) for v in keep["pitch_deg"]])
    ib = np.ix_([int(np.argmin(abs(tb["tsr"] - v))) for v in keep["tsr"]],
                [int(np.argmin(abs(tb["pitch_deg"] - v))) for v in keep["pitch_deg"]])
    out = {"points": int(keep["tsr"].size * keep["pitch_deg"].size)}
    for key in ("cp", "ct"):
        a, b = ta[key][ia], tb[key][ib]
        d = b - a
        i, j = np.unravel_index(int(np.argmax(np.abs(d))), d.shape)
        out[key] = {"max_diff": float(d[i, j]), "pitch_deg": float(keep["pitch_deg"][j]),
                    "tsr": float(keep["tsr"][i]), "a": float(a[i, j]), "b": float(b[i, j]),
                    "rms": float(np.sqrt(np.mean(d ** 2)))}
    return out


# --- CLI ---------------------------------------------------------------------------------------
def _grid(text: str) -> np.ndarray:
    """'start:stop:step' (inclusive) or 'a,b,c'."""
    try:
        if ":" in text:
            a, b, s = (float(v) for v in text.split(":"))
            if s <= 0:
                raise ValueError
            return np.round(np.arange(a, b + 0.5 * s, s), 10)
        return np.array([float(v) for v in text.split(",")])
    except ValueError:
        raise AeroTableError(f"bad grid '{text}': use start:stop:step or a comma list") from None


def _pairs(items, cast=str) -> dict:
    out = {}
    for item in items or []:
        if "=" not in item:
            raise AeroTableError(f"expected name=value, got '{item}'")
        k, v = item.split("=", 1)
        try:
            out[k.strip()] = cast(v.strip())
        except ValueError:
            raise AeroTableError(f"bad value in '{item}'") from None
    return out


def add_cli(subparsers) -> None:
    """Add the ``aero-tables`` sub-command to an argparse sub-parsers object."""
    p = subparsers.add_parser(
        "aero-tables", help="generate Cp/Ct tables (pitch x TSR) from a turbine FMU",
        description="Drive a turbine FMU over a pitch x TSR grid with the rotor speed held and "
                    "write Cp/Ct/Cq tables (ROSCO text format) for the reduced model.")
    p.add_argument("fmu", help="FMU file or bundled plant name (e.g. nrel5mw)")
    p.add_argument("--out", required=True, help="output table file")
    p.add_argument("--pitch", default="-5:30:1", help="pitch grid, deg: start:stop:step or a,b,c (write --pitch=-5:30:1 when it starts negative)")
    p.add_argument("--tsr", default="2:14.5:0.5", help="TSR grid: start:stop:step or a,b,c")
    p.add_argument("--wind", type=float, default=10.0, help="steady wind speed, m/s")
    p.add_argument("--settle", type=float, default=5.0, help="settling time per point, s")
    p.add_argument("--average", type=float, default=5.0, help="averaging time per point, s")
    p.add_argument("--step", type=float, default=0.05, help="communication step, s")
    p.add_argument("--rotor-radius", type=float, default=None, help="m (default: FMU parameter)")
    p.add_argument("--air-density", type=float, default=None, help="kg/m^3 (default: FMU's)")
    p.add_argument("--map", action="append", metavar="KEY=VAR",
                   help="variable map entry, e.g. aero_torque=RtAeroMxh (repeatable)")
    p.add_argument("--set", action="append", metavar="VAR=VALUE",
                   help="FMU start value, e.g. shear_exp=0 (repeatable)")
    p.add_argument("--note", action="append", default=[],
                   help="extra header line, e.g. a data attribution (repeatable)")
    p.add_argument("--compare", default=None, metavar="TABLE",
                   help="after writing, print (JSON) the largest Cp/Ct differences from TABLE "
                        "on the common grid points (table_differences)")
    p.set_defaults(func=run_cli)


def run_cli(args) -> int:
    """Run the ``aero-tables`` sub-command; print the written path.  Exit code 0/1/2."""
    import sys

    try:
        path = generate_tables(
            args.fmu, args.out, _grid(args.pitch), _grid(args.tsr), args.wind,
            variable_map=_pairs(args.map), settle_time=args.settle, average_time=args.average,
            step=args.step, rotor_radius=args.rotor_radius, air_density=args.air_density,
            start_values=_pairs(args.set, float), notes=args.note)
    except AeroTableError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except Exception as exc:  # FMU failure
        print(f"error: table generation failed: {exc}", file=sys.stderr)
        return 1
    print(path)
    if getattr(args, "compare", None):
        import json

        try:
            print(json.dumps(table_differences(args.compare, path)))
        except (AeroTableError, ValueError, OSError) as exc:
            print(f"error: --compare: {exc}", file=sys.stderr)
            return 2
    return 0

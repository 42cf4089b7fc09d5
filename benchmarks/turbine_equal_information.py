"""Turbine controllers under equal information (issue 14): the baseline PI, ROSCO and the
adaptive NMPC all read the same noisy measured signals from ``turbine_sensors``
(cosim.controllers.turbine.sensors: generator speed, pitch, generator torque, electrical power,
tower-top acceleration); the NMPC estimates the rotor-effective wind with ROSCO's EKF
(cosim.controllers.turbine.estimation) and trains on those signals.  ROSCO also reads the
(noisy) nacelle wind channel, which its estimator uses only to start and when it leaves its
operating range.

    python benchmarks/turbine_equal_information.py [--speeds 15 18 22] [--seeds 11]
        [--stop 120] [--ecg] [--ecg-stop 60] [--controllers pi rosco nmpc nmpc_off]
        [--wind hub_point|full_field] [--plant nrel5mw|nrel5mw_exudyn] [--nmpc-model NAME]
        [--nmpc-set KEY=VALUE ...] [--plant-set KEY=VALUE ...] [--rosco-notch RAD_S] [--out DIR]

``--plant`` picks the plant (``cosim.plants``); the NMPC's reduced model (``--nmpc-model``)
defaults to the one of the same name when ``cosim.reduced_models`` has it (``nrel5mw_exudyn``:
Cp/Ct tables identified from the exudyn plant), else ``nrel5mw``.  ``nmpc_off`` is the NMPC with
learning off (``adaptive = false``).  ``--nmpc-set`` adds NMPC scenario keys to both NMPC
variants (values parsed as TOML, e.g. ``--nmpc-set wind_method='"ekf"'`` or ``speed_corner=4``,
or a table: ``'weight_schedule={variable="wind", points=[15,18,22], pitch_rate=[1,1,10]}'``).
With ``--nmpc-set information='"preview"'`` the NMPC also reads the sensors' wind channel
(the field's rotor-disk average; a diagnosis, not equal information).
``--plant-set`` adds plant parameters (FMU start values) to every run, e.g.
``--plant-set blade_torsion=1`` for the exudyn plant with blade torsion.  ``--rosco-notch W`` gives ROSCO the same drive-train notch on its generator speed that
``--nmpc-set notch_frequency=W`` gives the NMPC (a copy of ROSCO's NREL-5MW DISCON.IN with
F_NumNotchFilts = 1, F_NotchFreqs = W rad/s, F_NotchBetaNum = 0, F_NotchBetaDen = 0.25, the NMPC's
defaults, and F_GenSpdNotch_N = 1, F_GenSpdNotch_Ind = 1).

Turbulence: IEC category A, the first 30 s left out.  ``--wind hub_point`` (default): one
hub-point series applied over the rotor with power-law shear (scenarios/wind_turbulence.toml);
``--wind full_field``: a 13 x 13 field over the rotor (u, IEC Kaimal spectrum and coherence,
alpha = 0.2, ``cosim wind-field``, written once per speed and seed into DIR/fields/) sampled by
the plant at every blade element (rotational sampling); the wind source outputs the field's
rotor-disk average, which ROSCO's (noisy) nacelle channel reads.  ECG: the paper's gust
(10.6 -> 25 m/s in 10 s from t = 20 s, 60 s).  ``nmpc_off``: the NMPC with learning off
(adaptive = false).  Prints one line per run and, last, one JSON object with rotor_speed_std /
rotor_speed_overshoot per case.
"""
from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

OMEGA_R = 1.2671090   # rad/s, Jonkman et al. 2009, table 1-1
SENSED = ("gen_speed", "rotor_speed", "pitch", "gen_torque", "elec_power", "tower_top_acc")
READS = {
    "pi": ("gen_speed", "pitch"),
    "rosco": ("gen_speed", "rotor_speed", "pitch", "gen_torque", "elec_power", "tower_top_acc",
              "wind_speed"),
    "nmpc": ("gen_speed", "pitch", "gen_torque", "tower_top_acc"),
}
READS["nmpc_off"] = READS["nmpc"]
CONTROLLER = {"pi": "turbine_pi", "rosco": "rosco", "nmpc": "nmpc_turbine",
              "nmpc_off": "nmpc_turbine"}
#: the run's plant and NMPC reduced model (``--plant``, ``--nmpc-model``); ROSCO's keys
PLANT = {"plant": "nrel5mw", "model": "nrel5mw", "nmpc": {}, "rosco": {}, "params": {}}
#: DISCON.IN lines of a generator-speed notch (ROSCO 2.10.6 input names), value by key
NOTCH_KEYS = ("F_NumNotchFilts", "F_NotchFreqs", "F_NotchBetaNum", "F_NotchBetaDen",
              "F_GenSpdNotch_N", "F_GenSpdNotch_Ind")


def nmpc_model(plant: str) -> str:
    """The reduced model named like ``plant`` if registered, else ``nrel5mw``."""
    from cosim.core import registry

    return plant if plant in registry.names("reduced_model") else "nrel5mw"


def connections(kind: str) -> list[str]:
    """Plant -> sensors -> controller -> plant for controller ``kind`` (pi, rosco, nmpc)."""
    c = ["wind.wind_speed -> plant.wind_speed", "wind.wind_speed -> sens.wind_speed"]
    c += [f"plant.{s} -> sens.{s}" for s in SENSED]
    c += [f"sens.{s} -> ctrl.{s}" for s in READS[kind]]
    if kind.startswith("nmpc") and PLANT["nmpc"].get("information") == "preview":
        c.append("sens.wind_speed -> ctrl.wind_speed")   # diagnosis only: not equal information
    if kind == "rosco":
        c.append("plant.azimuth -> ctrl.azimuth")
    return c + ["ctrl.pitch_command -> plant.pitch_command",
                "ctrl.gen_torque_command -> plant.gen_torque_command"]


def nmpc_keys(items, flag: str = "--nmpc-set") -> dict:
    """['key=value', ...] (TOML values; a bare word is taken as a string) -> dict."""
    import tomllib

    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise SystemExit(f"error: {flag} expects KEY=VALUE, got '{item}'")
        try:
            out[key.strip()] = tomllib.loads(f"v = {value}")["v"]
        except tomllib.TOMLDecodeError:
            out[key.strip()] = value
    return out


def notched_infile(dest: Path, frequency: float, beta_num: float = 0.0,
                   beta_den: float = 0.25) -> Path:
    """A copy of the installed ROSCO's NREL-5MW DISCON.IN at ``dest`` with one notch
    (``frequency`` rad/s, ROSCO's F_NotchBetaNum / F_NotchBetaDen) on the generator speed."""
    from cosim.controllers.turbine.discon import patch_infile, rosco_paths

    patch_infile(rosco_paths()[1], dest, 0)
    values = dict(zip(NOTCH_KEYS, (1, frequency, beta_num, beta_den, 1, 1)))
    lines = []
    for line in dest.read_text().splitlines():
        _, sep, comment = line.partition("!")
        key = comment.split()[0] if comment.split() else ""
        lines.append(f"{values.pop(key):<20g}{sep}{comment}" if key in values else line)
    if values:
        raise SystemExit(f"error: ROSCO's DISCON.IN has no {', '.join(values)} line")
    dest.write_text("\n".join(lines) + "\n")
    return dest


def scenario(kind: str, wind: dict, plant: dict, stop: float, start: float, seed: int,
             plant_name: str = "nrel5mw", model: str = "nrel5mw") -> dict:
    params = {}
    if kind.startswith("nmpc"):
        params = {"adaptive": kind == "nmpc", "model": model, **PLANT["nmpc"]}
    elif kind == "rosco":
        params = dict(PLANT["rosco"])
    ctrl = {"controller": CONTROLLER[kind], "step": 0.05, "parameters": params}
    return {
        "name": f"equal_information_{kind}", "seed": seed, "connections": connections(kind),
        "simulation": {"stop_time": stop, "step": 0.05, "algorithm": "gauss-seidel"},
        "components": {"plant": {"plant": plant_name, "parameters": {**plant, **PLANT["params"]}},
                       "wind": wind,
                       "sens": {"controller": "turbine_sensors", "parameters": {"seed": seed}},
                       "ctrl": ctrl},
        "metrics": {
            "rotor_speed_std": {"kind": "std", "signal": "plant.rotor_speed",
                                "reference": OMEGA_R, "start": start},
            "rotor_speed_overshoot": {"kind": "max", "signal": "plant.rotor_speed",
                                      "reference": OMEGA_R, "start": start}},
        "output": {"plots": False},
    }


def turbulence(kind, speed, seed, stop, field=None):
    """Turbulence scenario; field: a full-field file (None: the hub-point series)."""
    wind = {"source": "wind_turbulence", "parameters": {
        "mean_speed": speed, "turbulence_class": "A", "seed": seed, "duration": max(stop, 60.0),
        "dt": 0.05, "hub_height": 90.0}}
    plant = {"rotor_speed_0": OMEGA_R, "pitch_0": 0.15, "gen_torque_0": 43093.55,
             "init_steady": 1}
    if field is not None:
        wind["parameters"].update(model="full_field", field_file=str(field))
        plant["wind_field_file"] = str(field)
    return scenario(kind, wind, plant, stop, 30.0, seed, PLANT["plant"], PLANT["model"])


def field_file(folder: Path, speed: float, seed: int, stop: float) -> Path:
    """The full-field file of (speed, seed), written once (13 x 13 points, u, 0.05 s)."""
    from cosim.models.turbine.turbulence_field import generate_field

    path = folder / f"ntm_A_{speed:g}ms_s{seed}_{max(stop, 60.0):g}s.npz"
    if not path.is_file():
        generate_field(speed, "A", seed=seed, duration=max(stop, 60.0), dt=0.05,
                       hub_height=90.0).save(path)
    return path


def ecg(kind, seed, stop=60.0):
    wind = {"source": "wind_ecg", "parameters": {"preset": "paper", "start_time": 20.0}}
    plant = {"rotor_speed_0": 1.2348, "pitch_0": 0.0, "gen_torque_0": 36100.0, "init_steady": 1}
    return scenario(kind, wind, plant, stop, 0.0, seed, PLANT["plant"], PLANT["model"])


def run(sc: dict, out: Path) -> dict:
    from cosim.run.scenario_runner import run_scenario

    res = run_scenario(sc, out)
    if not res.ok:
        return {"error": str(res.error)}
    m = res.metrics
    keep = {k: m[k] for k in ("rotor_speed_std", "rotor_speed_overshoot")}
    for key in ("solver_failures", "prediction_error_first", "prediction_error_last",
                "prediction_error_untrained_last", "prediction_error_network_last",
                "gate_gain_mean", "gate_gain_mean_last", "gate_open_fraction"):
        if key in m.get("ctrl", {}):
            keep[key] = m["ctrl"][key]
    keep["real_time_factor"] = m.get("real_time_factor")
    return keep


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speeds", type=float, nargs="*", default=[15.0, 18.0, 22.0])
    ap.add_argument("--seeds", type=int, nargs="*", default=[11])
    ap.add_argument("--stop", type=float, default=120.0)
    ap.add_argument("--ecg", action="store_true", help="also the paper's gust")
    ap.add_argument("--ecg-stop", type=float, default=60.0, help="ECG run length, s")
    ap.add_argument("--controllers", nargs="*", default=["pi", "rosco", "nmpc"],
                    choices=sorted(CONTROLLER))
    ap.add_argument("--wind", choices=("hub_point", "full_field"), default="hub_point")
    ap.add_argument("--plant", default="nrel5mw", help="plant (cosim.plants), e.g. nrel5mw_exudyn")
    ap.add_argument("--nmpc-model", default=None,
                    help="NMPC reduced model (default: the plant's own if registered)")
    ap.add_argument("--nmpc-set", nargs="*", default=[], metavar="KEY=VALUE",
                    help="NMPC scenario keys for both NMPC variants (TOML values)")
    ap.add_argument("--plant-set", nargs="*", default=[], metavar="KEY=VALUE",
                    help="plant parameters for every run, e.g. blade_torsion=1 (TOML values)")
    ap.add_argument("--rosco-notch", type=float, default=0.0, metavar="RAD_S",
                    help="ROSCO's generator-speed notch, rad/s (0: off, ROSCO's NREL-5MW deck)")
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    PLANT.update(plant=args.plant, model=args.nmpc_model or nmpc_model(args.plant),
                 nmpc=nmpc_keys(args.nmpc_set), params=nmpc_keys(args.plant_set, "--plant-set"))
    if args.rosco_notch < 0:
        raise SystemExit(f"error: --rosco-notch must be >= 0, got {args.rosco_notch:g}")
    root = Path(args.out or tempfile.mkdtemp(prefix="equal_information_"))
    if args.rosco_notch > 0:
        root.mkdir(parents=True, exist_ok=True)
        PLANT["rosco"] = {"infile": str(notched_infile(root / "DISCON_notch.IN",
                                                       args.rosco_notch))}
    results = {}

    def field(v, s):
        return field_file(root / "fields", v, s, args.stop) if args.wind == "full_field" else None

    cases = [(f"turb{v:g}_s{s}", lambda k, v=v, s=s: turbulence(k, v, s, args.stop, field(v, s)))
             for v in args.speeds for s in args.seeds]
    if args.ecg:
        cases.append(("ecg", lambda k: ecg(k, 0, args.ecg_stop)))
    for case, make in cases:
        for kind in args.controllers:
            r = run(make(kind), root / case / kind)
            results[f"{case}/{kind}"] = r
            print(case, kind, json.dumps(r), flush=True)
    print(json.dumps(results))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

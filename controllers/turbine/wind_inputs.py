"""Wind signal sources (Python components): steady wind, IEC extreme coherent gust, IEC NTM
turbulence (pyconturb, generated once in setup, or read from a full-field file) and wind files
(CSV or TurbSim .bts).

Each has no inputs and the output ``wind_speed`` [m/s] (hub-height longitudinal speed, or the
rotor-disk average when asked for).  Like ``cosim.core.signals``, the output after ``step(t, h)`` is
the signal at t, held over [t, t + h).
Formulas live in ``cosim.models.turbine.wind``.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from cosim.controllers.turbine.turbulence_cache import cached_turbulence
from cosim.core.component import PythonComponent
from cosim.core.settings import as_dict, setting
from cosim.models.turbine import wind
from cosim.models.turbine.rotor_sampling import FieldSampler
from cosim.models.turbine.turbulence_field import TurbulenceField


@dataclass
class WindSteadySettings:
    speed: float = setting(11.4, unit="m/s", doc="wind speed")


@dataclass
class WindGustSettings:
    v_hub: float = setting(10.6, unit="m/s", doc="hub-height wind before the gust")
    amplitude: float = setting(15.0, unit="m/s", doc="gust amplitude V_cg")
    rise_time: float = setting(10.0, unit="s", doc="rise time T (> 0)")
    start_time: float = setting(0.0, unit="s", doc="start of the gust")
    preset: str = setting("", choices=("", *wind.ECG_PRESETS),
                          doc="'iec' or 'paper' fills the values it defines ('': none)")
    paper: bool = setting(False, doc="short for preset = 'paper'")


@dataclass
class WindTurbulenceSettings:
    mean_speed: float = setting(15.0, unit="m/s", doc="hub-height mean wind speed")
    turbulence_class: str = setting("A", doc="IEC turbulence class: A+, A, B or C")
    seed: int = setting(0, doc="seed of the random phases")
    duration: float = setting(300.0, unit="s", min=0.0, doc="length of the (periodic) series")
    dt: float = setting(0.05, unit="s", min=0.0, doc="sample step of the series")
    hub_height: float = setting(90.0, unit="m", doc="hub height")
    grid: int = setting(1, min=1, doc="1: hub point; odd n > 1: n x n grid over the rotor")
    rotor_diameter: float = setting(126.0, unit="m", doc="rotor diameter (grid, rotor average)")
    alpha: float = setting(0.2, doc="power-law shear exponent")
    output: str = setting("", choices=("", "hub", "rotor_average"),
                          doc="signal output ('': rotor_average with a grid or a full field, else hub)")
    start_time: float = setting(0.0, unit="s", doc="simulation time of the series' t = 0")
    model: str = setting("hub_point", choices=("hub_point", "full_field"),
                         doc="'hub_point': generate the series here; 'full_field': read field_file "
                             "(the plant samples the same file per blade element)")
    field_file: str = setting("", path=True,
                              doc="full-field wind file (.npz, `cosim wind-field`), model = "
                                  "'full_field' only")


@dataclass
class WindFileSettings:
    path: str = setting("", path=True, doc="CSV or TurbSim .bts file (required)")
    format: str = setting("", choices=("", "csv", "bts"), doc="'' = by the file's extension")
    column: str = setting("wind_speed", doc="CSV column of the wind speed")
    time_column: str = setting("time", doc="CSV column of the time")
    output: str = setting("hub", choices=("hub", "rotor_average"), doc="signal output (.bts)")
    hub_height: float = setting(0.0, unit="m", doc="hub height (0: the file's)")
    rotor_diameter: float = setting(126.0, unit="m", doc="rotor diameter (rotor average)")
    time_offset: float = setting(0.0, unit="s", doc="file time = simulation time - offset")
    periodic: bool = setting(False, doc="CSV: wrap around instead of holding the last value")


class WindSteady(PythonComponent):
    """Constant wind.  Parameter ``speed`` [m/s]."""

    OUTPUTS = {"wind_speed": 0.0}
    UNITS = {"wind_speed": "m/s"}
    Settings = WindSteadySettings

    def setup(self, t0: float) -> None:
        self.outputs["wind_speed"] = float(self.p("speed"))

    def step(self, t: float, h: float) -> None:
        self.outputs["wind_speed"] = float(self.p("speed"))


class WindGust(PythonComponent):
    """IEC 61400-1 extreme coherent gust (ECG).

    Parameters: v_hub [m/s], amplitude V_cg [m/s], rise_time T [s], start_time [s];
    ``preset`` = "" (use the values given), "iec" (V_cg = 15 m/s, T = 10 s) or "paper"
    (10.6 -> 25 m/s in 10 s, Bottasso et al. 2006); ``paper = true`` is short for
    preset = "paper".  A preset fills the values it defines; explicitly given parameters win
    (so ``preset = "paper", start_time = 20`` moves the paper's gust to t = 20 s).
    """

    OUTPUTS = {"wind_speed": 0.0}
    UNITS = {"wind_speed": "m/s"}
    Settings = WindGustSettings

    def __init__(self, name: str, **parameters):
        super().__init__(name, **parameters)
        preset = "paper" if self.p("paper") else str(self.p("preset") or "")
        if preset:
            if preset not in wind.ECG_PRESETS:
                raise ValueError(f"component '{name}': unknown gust preset '{preset}'; "
                                 f"known: {', '.join(wind.ECG_PRESETS)}")
            filled = {k: v for k, v in wind.ECG_PRESETS[preset].items() if k not in parameters}
            self.settings = replace(self.settings, **filled)
            self.parameters = as_dict(self.settings)
        if float(self.p("rise_time")) <= 0:
            raise ValueError(f"component '{name}': rise_time must be > 0 s")

    def speed(self, t: float) -> float:
        return wind.ecg_speed(t, float(self.p("v_hub")), float(self.p("amplitude")),
                              float(self.p("rise_time")), float(self.p("start_time")))

    def setup(self, t0: float) -> None:
        self.outputs["wind_speed"] = self.speed(t0)

    def step(self, t: float, h: float) -> None:
        self.outputs["wind_speed"] = self.speed(t)


class _FieldSource(PythonComponent):
    """Shared sampling of a cosim.models.turbine.wind.WindField (hub point or rotor average)."""

    field: wind.WindField | None = None

    def _init_series(self, which: str, hub_height: float, radius: float) -> None:
        self._series = self.field.series(which, hub_height, radius)
        self._hub = self.field.series("hub")

    def _sample(self, t: float) -> None:
        self.outputs["wind_speed"] = self.field.sample(self._series, t)
        if "wind_speed_hub" in self.outputs:
            self.outputs["wind_speed_hub"] = self.field.sample(self._hub, t)

    def step(self, t: float, h: float) -> None:
        self._sample(t)

    def metrics(self) -> dict:
        if self.field is None:
            return {}
        return {"wind_mean_m_s": float(np.mean(self._series)),
                "wind_std_m_s": float(np.std(self._series))}


class WindTurbulence(_FieldSource):
    """IEC normal turbulence model (u component) generated by pyconturb in setup.

    Parameters: mean_speed [m/s], turbulence_class ("A+", "A", "B", "C"), seed (int),
    duration [s] (the series repeats afterwards: FFT synthesis is periodic), dt [s] sample
    step, hub_height [m], grid (1 = hub point; odd n > 1 = n x n grid over the rotor),
    rotor_diameter [m], alpha (shear exponent), output ("hub" or "rotor_average"; with a grid
    the default is the rotor average and ``wind_speed_hub`` is output too), start_time [s]
    (the series' t = 0 is mapped to this simulation time).

    ``model = "full_field"`` reads the field file ``field_file`` instead
    (``cosim.models.turbine.turbulence_field``; give the plant the same file as
    ``wind_field_file``): the output is the field's rotor-disk average (default) or its hub
    value, ``wind_speed_hub`` the hub value; the generation parameters are then the file's.
    """

    OUTPUTS = {"wind_speed": 0.0}
    UNITS = {"wind_speed": "m/s"}
    Settings = WindTurbulenceSettings

    def __init__(self, name: str, **parameters):
        super().__init__(name, **parameters)
        wind.i_ref(self.p("turbulence_class"))  # validate early (clear ValueError)
        grid = int(self.p("grid"))
        if grid < 1 or grid % 2 == 0:
            raise ValueError(f"component '{name}': grid must be 1 or an odd number > 1")
        full = self.p("model") == "full_field"
        if full and not self.p("field_file"):
            raise ValueError(f"component '{name}': model = 'full_field' needs field_file "
                             "(write one with `cosim wind-field`)")
        self._which = str(self.p("output") or ("rotor_average" if grid > 1 or full else "hub"))
        if self._which not in ("hub", "rotor_average"):
            raise ValueError(f"component '{name}': output must be 'hub' or 'rotor_average'")
        if grid > 1 or full:
            self.outputs["wind_speed_hub"] = 0.0

    def setup(self, t0: float) -> None:
        if self.p("model") == "full_field":
            self._setup_full_field()
            self._sample(t0)
            return

        # generated once per machine for the same arguments (a sweep's runs share winds)
        self.field = cached_turbulence(
            mean_speed=float(self.p("mean_speed")), turbulence_class=str(self.p("turbulence_class")),
            seed=int(self.p("seed")), duration=float(self.p("duration")),
            dt=float(self.p("dt")), hub_height=float(self.p("hub_height")),
            grid=int(self.p("grid")), rotor_diameter=float(self.p("rotor_diameter")),
            alpha=float(self.p("alpha")))
        self._init_series(self._which, float(self.p("hub_height")),
                          0.5 * float(self.p("rotor_diameter")))
        self._sample(t0)

    def _setup_full_field(self) -> None:
        """Hub and rotor-average series of the field file (the rotor average over the disk of
        radius rotor_diameter / 2 at hub_height, ``FieldSampler.rotor_average``)."""
        box = TurbulenceField.load(self.p("field_file"))
        smp, hh = FieldSampler(box), float(self.p("hub_height"))
        radius = 0.5 * float(self.p("rotor_diameter"))
        hub = np.array([smp.hub(t, hh) for t in box.t])
        avg = np.array([smp.rotor_average(t, hh, radius) for t in box.t])
        self.field = wind.WindField(t=box.t - box.t[0], u=np.c_[hub, avg], y=np.zeros(2),
                                    z=np.full(2, hh), periodic=box.periodic)
        self._hub, self._series = hub, (avg if self._which == "rotor_average" else hub)
        self._box_header = box.header

    def _sample(self, t: float) -> None:
        super()._sample(t - float(self.p("start_time")))

    def metrics(self) -> dict:
        m = super().metrics()
        if m and self.p("model") == "full_field":
            m["field_seed"] = self._box_header.get("seed")
            m["wind_hub_std_m_s"] = float(np.std(self._hub))
        elif m:
            m["ntm_sigma1_m_s"] = wind.ntm_sigma(float(self.p("mean_speed")),
                                                 str(self.p("turbulence_class")))
        return m


class WindFile(_FieldSource):
    """Wind from a file: CSV (columns ``time_column``, ``column``) or TurbSim ``.bts``.

    Parameters: path (in a scenario, relative to the scenario file), format ("" =
    by extension, "csv", "bts"), column / time_column (CSV), output ("hub" or "rotor_average",
    .bts only), hub_height [m] and rotor_diameter [m] (rotor average; hub_height 0 = the
    file's), time_offset [s] (file time = simulation time - time_offset), periodic (CSV: wrap
    around instead of holding the last value).
    """

    OUTPUTS = {"wind_speed": 0.0}
    UNITS = {"wind_speed": "m/s"}
    Settings = WindFileSettings

    def __init__(self, name: str, **parameters):
        super().__init__(name, **parameters)
        if not self.p("path"):
            raise ValueError(f"component '{name}': parameter 'path' is required")
        fmt = str(self.p("format") or Path(self.p("path")).suffix.lstrip(".")).lower()
        if fmt not in ("csv", "bts"):
            raise ValueError(f"component '{name}': cannot tell the wind file format of "
                             f"'{self.p('path')}' (use format = 'csv' or 'bts')")
        self._format = fmt
        self._csv = None

    def setup(self, t0: float) -> None:
        self._csv = None
        path = Path(self.p("path"))
        if not path.is_file():
            raise FileNotFoundError(f"component '{self.name}': wind file '{path}' not found")
        hub_height = float(self.p("hub_height"))
        if self._format == "bts":
            self.field, header = wind.read_bts(path)
            hub_height = hub_height or header["z_hub"]
            which = str(self.p("output"))
        else:
            t, v = wind.read_wind_csv(path, str(self.p("column")), str(self.p("time_column")))
            self._csv = (t, v)  # sampled by np.interp (any time grid; held or wrapped)
            self.field = wind.WindField(t=t, u=v[:, None], y=np.zeros(1),
                                        z=np.full(1, hub_height), periodic=bool(self.p("periodic")))
            which = "hub"
        self._init_series(which, hub_height, 0.5 * float(self.p("rotor_diameter")))
        self._sample(t0)

    def _sample(self, t: float) -> None:
        tf = t - float(self.p("time_offset"))
        csv_data = self._csv
        if csv_data is not None:
            tt, vv = csv_data
            if self.p("periodic") and len(tt) > 1:
                tf = tt[0] + (tf - tt[0]) % (tt[-1] - tt[0])
            self.outputs["wind_speed"] = float(np.interp(tf, tt, vv))
            return
        super()._sample(tf)

"""TurbineSensors: the measured signals every turbine controller reads (equal information).

Each input (the plant's exact signal at the sample time t) is output with additive zero-mean
Gaussian white noise of the standard deviation below, drawn from ``seed`` at every component
step; ``wind_speed`` (only for a preview-sensor case) is also delayed by ``wind_delay`` s.
Filtering is the controllers' own (documented there): the baseline PI low-passes the generator
speed at 0.25 Hz (Jonkman et al. 2009, table 7-2), ROSCO at F_LPFCornerFreq = 1.5708 rad/s
(its NREL-5MW DISCON.IN), the NMPC's estimator as in cosim.controllers.turbine.estimation.

Noise levels (defaults; ASSUMED, no measured sensor specification of the 5-MW is published):
generator speed 0.1 rad/s HSS (0.08 % of rated 122.9 rad/s; an incremental encoder sampled at
20 Hz), pitch 0.05 deg (0.000873 rad), generator torque 0.5 % of rated (215 N m), electrical
power 0.5 % of rated (25 kW), tower-top fore-aft acceleration 0.02 m/s^2 (a MEMS
accelerometer), preview wind 0.5 m/s.  Set any to 0 for a noise-free channel.

Inputs / outputs (same names; SI units): gen_speed rad/s, rotor_speed rad/s, pitch rad,
gen_torque N m, elec_power W, tower_top_acc m/s^2, wind_speed m/s.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from cosim.core.component import PythonComponent
from cosim.core.settings import setting

CHANNELS = ("gen_speed", "rotor_speed", "pitch", "gen_torque", "elec_power", "tower_top_acc",
            "wind_speed")
#: unit of each channel (``cosim.core.units`` names), the same on the input and the output
CHANNEL_UNITS = {"gen_speed": "rad/s", "rotor_speed": "rad/s", "pitch": "rad",
                 "gen_torque": "N.m", "elec_power": "W", "tower_top_acc": "m/s2",
                 "wind_speed": "m/s"}


@dataclass
class TurbineSensorsSettings:
    gen_speed_noise: float = setting(0.1, unit="rad/s", min=0.0, doc="std of the generator-speed noise (HSS)")
    rotor_speed_noise: float = setting(0.1 / 97.0, unit="rad/s", min=0.0, doc="std of the rotor-speed noise")
    pitch_noise: float = setting(0.000873, unit="rad", min=0.0, doc="std of the pitch noise (0.05 deg)")
    gen_torque_noise: float = setting(215.0, unit="N m", min=0.0, doc="std of the generator-torque noise")
    elec_power_noise: float = setting(25.0e3, unit="W", min=0.0, doc="std of the electrical-power noise")
    tower_top_acc_noise: float = setting(0.02, unit="m/s^2", min=0.0, doc="std of the tower-top acceleration noise")
    wind_speed_noise: float = setting(0.5, unit="m/s", min=0.0, doc="std of the preview wind sensor's noise")
    wind_delay: float = setting(0.0, unit="s", min=0.0, doc="delay of the preview wind sensor")
    seed: int = setting(0, doc="seed of the noise")


class TurbineSensors(PythonComponent):
    """Noisy (and, for the wind, delayed) samples of the plant's signals; module docstring."""

    INPUTS = {c: 0.0 for c in CHANNELS}
    OUTPUTS = {c: 0.0 for c in CHANNELS}
    UNITS = CHANNEL_UNITS
    Settings = TurbineSensorsSettings

    def setup(self, t0: float) -> None:
        self._rng = np.random.default_rng(int(self.p("seed")))
        self._wind: deque[float] = deque()
        self._sigma = np.array([float(self.p(f"{c}_noise")) for c in CHANNELS])

    def _sample(self, h: float) -> None:
        values = np.array([self.inputs[c] for c in CHANNELS], float)
        values = values + self._sigma * self._rng.standard_normal(len(CHANNELS))
        n = 0 if h <= 0 else int(round(float(self.p("wind_delay")) / h))
        self._wind.append(values[-1])
        while len(self._wind) > n + 1:
            self._wind.popleft()
        values[-1] = self._wind[0]
        self.outputs.update(zip(CHANNELS, (float(v) for v in values)))

    def init_outputs(self, t0: float) -> None:
        self._sample(0.0)
        self._wind.clear()

    def step(self, t: float, h: float) -> None:
        self._sample(h)

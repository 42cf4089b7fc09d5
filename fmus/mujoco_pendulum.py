"""The bundled MuJoCo double inverted pendulum on a cart (registered as ``pendulum_mujoco`` in
``cosim.plants``): ``models/data/pendulum_mujoco.xml`` wrapped by ``cosim.fmus.mujoco_wrap``."""
from __future__ import annotations

from pathlib import Path

from cosim.fmus.mujoco_wrap import wrap_mujoco
from cosim.models import __path__ as models_path


def model_path() -> Path:
    """The MJCF file (Bogdanov 2004 parameters, see the comment at its top)."""
    return Path(models_path[0]) / "data" / "pendulum_mujoco.xml"


def build(force: bool = False) -> Path:
    """Path of the (cached) FMU of the MuJoCo pendulum."""
    return wrap_mujoco(model_path(), force=force)

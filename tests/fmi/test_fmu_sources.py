"""A table source driving an FMU with the timing of ``fmpy.simulate_fmu(input=...)`` on the same
FMU: under both algorithms, from the table's t0 value on, integer columns held and float columns
linearly interpolated."""
from __future__ import annotations

import numpy as np
import pytest

from cosim.core.signals import Table
from cosim.core.system import Connection
from cosim.fmi import FMUComponent
from cosim.master.execution import Execution as Master
from cosim.master.observers import Recorder

TABLE = "time,level,power\n0,5,1.0\n0.2,-2,3.0\n0.5,7,2.0\n1,7,2.0\n"  # times on the grid


def fmpy_outputs(fmu, stop, h):
    from fmpy import simulate_fmu

    rows = [tuple(float(x) for x in line.split(",")) for line in TABLE.splitlines()[1:]]
    signal = np.array([(t, int(lv), p) for t, lv, p in rows],
                      dtype=[("time", float), ("u_Int32", np.int32), ("u_Float64", float)])
    return simulate_fmu(str(fmu), stop_time=stop, output_interval=h, input=signal,
                        output=["y_Int32", "y_Float64"])


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_table_drives_fmu_like_fmpy_input(tmp_path, all_types_fmu, algorithm):
    (tmp_path / "t.csv").write_text(TABLE)
    stop, h = 1.0, 0.1
    # the plant is named first: under jacobi the table is still evaluated at t before routing
    comps = {"plant": FMUComponent("plant", all_types_fmu), "tab": Table("tab", file=str(tmp_path / "t.csv"))}
    conns = [Connection("tab", "level", "plant", "u_Int32"), Connection("tab", "power", "plant", "u_Float64")]
    rec = Recorder(None, [("plant", "y_Int32"), ("plant", "y_Float64"), ("tab", "level")])
    s = Master(comps, conns, step=h, stop_time=stop, algorithm=algorithm, observers=[rec]).run()
    assert s.error is None, s.error
    a = rec.array()
    ref = fmpy_outputs(all_types_fmu, stop, h)
    np.testing.assert_allclose(a[:, 0], ref["time"], atol=1e-12)
    np.testing.assert_array_equal(a[:, 1], ref["y_Int32"])
    np.testing.assert_allclose(a[:, 2], ref["y_Float64"], rtol=0, atol=1e-12)
    assert a[0, 1] == 5 and a[0, 2] == 1.0  # the table's t0 values, not the FMU's start values
    # integer column held: -2 from t = 0.2 to 0.5 (not interpolated between -2 and 7)
    np.testing.assert_array_equal(a[:, 3], [5, 5, -2, -2, -2, 7, 7, 7, 7, 7, 7])


def test_interpolation_setting(tmp_path):
    (tmp_path / "t.csv").write_text(TABLE)
    lin = Table("a", file=str(tmp_path / "t.csv"), interpolation="linear")
    hold = Table("b", file=str(tmp_path / "t.csv"), interpolation="hold")
    lin.step(0.1, 0.0)
    hold.step(0.375, 0.0)
    assert lin.outputs == {"level": pytest.approx(1.5), "power": pytest.approx(2.0)}
    assert hold.outputs == {"level": -2, "power": 3.0}
    with pytest.raises(ValueError, match="interpolation must be 'linear' or 'hold', got 'cubic'"):
        Table("c", file=str(tmp_path / "t.csv"), interpolation="cubic")

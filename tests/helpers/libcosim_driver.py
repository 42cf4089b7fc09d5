"""One FMU run alone by OSP libcosim (libcosimpy), an FMI importer the project did not write:
the reference the tests compare fmpy and cosim runs with."""
from __future__ import annotations

import numpy as np
import pytest


def one_fmu_rows(path, start, inputs, steps, h, outputs=None):
    """Outputs after each step of the FMU at ``path`` run alone by OSP libcosim (libcosimpy):
    ``start`` {name: value} as initial values, ``inputs(k)`` {name: value} overridden before
    step k, step ``h`` s; (output names, rows (steps, n_outputs)) for ``outputs`` (default: every
    output of the FMU).  Skips the test when libcosimpy is not installed."""
    libcosim = pytest.importorskip("libcosimpy.CosimExecution")
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    execution = libcosim.CosimExecution.from_step_size(round(h * 1e9))
    index = execution.add_local_slave(CosimLocalSlave(fmu_path=str(path), instance_name="plant"))
    assert index >= 0
    variables = execution.slave_variables(index)
    refs = {v.name.decode(): v.reference for v in variables}
    outs = list(outputs) if outputs is not None else \
        [v.name.decode() for v in variables if v.causality == 2]   # 2: output
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    override = CosimManipulator.create_override()
    execution.add_manipulator(override)
    for name, value in start.items():
        assert execution.real_initial_value(index, refs[name], value)
    rows = []
    for k in range(steps):
        u = inputs(k)
        assert override.slave_real_values(index, [refs[n] for n in u], list(u.values()))
        assert execution.step()
        rows.append(observer.last_real_values(index, [refs[n] for n in outs]))
    return outs, np.array(rows)

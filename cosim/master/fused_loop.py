"""The master loop of an FMU-only system as one generated function (the lean in-process path).

When every component is an FMI 2 Co-Simulation FMU whose whole step is one function
(``cosim.fmi.cosimulation.fast_step``: float inputs and outputs, the FMU's own C functions), every
component steps every communication step, and nothing else acts between steps (no event, no
manipulator, no step-size control, extrapolation, rollback, step timeout or component timing),
``run_fused`` takes all of ``Execution``'s steps in one generated Python function: per step the
row (a copy of each FMU's outputs), the routing of the connections (one subscript read and store
each), and per FMU the changed inputs written with ``fmi2SetReal``, ``fmi2DoStep``, the outputs
read with ``fmi2GetReal`` and checked finite, then every observer's ``record``.  The value
references, buffers, handles and step size are ctypes objects made once; no function of the
master is called per step: the same calls in the same order as the general loop
(``Execution._simulate`` -> ``Jacobi``/``GaussSeidel`` -> ``FMUComponent.step``), hence the same
rows bit for bit.

A failing FMU call is replayed through the general path (``cosim.master.algorithms.step_untimed`` with
the component's step raising the same exception), so the error (``SimulationError`` naming the
component, the time and the FMU's last log message; ``StepDiscarded``; ``TerminationRequested``)
is the one the general loop raises.  A component marked by the isolation child
(``_call_mark``: the shared header slot it writes before each call) is marked here as well.
"""
from __future__ import annotations

from ctypes import c_double

from cosim.core.component import Component
from cosim.core.errors import Interrupted
from cosim.master.algorithms import GaussSeidel, Jacobi, _check_outputs, step_untimed
from cosim.master.manipulators import EventManipulator

_WARNING = 1  # statuses above fmi2Warning are failures


def _eligible(c) -> bool:
    """An FMI 2 CS FMU (``cosim.fmi.FMUComponent``, whose class marks its step with
    ``fused_step``) stepped by its fast step, every step, with plain inputs."""
    step = getattr(type(c), "step", None)
    if step is None or step is not getattr(type(c), "fused_step", None):
        return False  # not an FMU component, or a subclass with a step of its own
    if getattr(c, "_fast_step", None) is None or c.samples_at_step_start:
        return False
    if c.rate != 1 or getattr(c, "step_timeout", None) is not None:
        return False
    if type(c).set_inputs is not Component.set_inputs:
        return False
    # an instance's own step: only the isolation child's call marks, which the loop writes too
    return "step" not in vars(c) or getattr(c, "_call_mark", None) is not None


def can_fuse(ex, active: list) -> bool:
    """Whether ``run_fused`` applies to the execution ``ex`` (``active``: its manipulators that
    act, none allowed)."""
    alg = ex.algorithm
    if ex.step_controller is not None or active or type(alg) not in (Jacobi, GaussSeidel):
        return False
    if alg.timed or alg.rollback or alg.extrapolation is not None or alg._every is None:
        return False
    if getattr(alg, "clocks", None) is not None:  # FMI 3 clock ticks at each point
        return False
    if any(not (isinstance(m, EventManipulator) and not m.events) for m in ex.manipulators):
        return False
    return bool(ex.components) and all(_eligible(c) for c in ex.components.values())


def run_fused(ex, active: list, interrupts) -> int:
    """Take every communication step of ``ex`` in one generated loop when ``can_fuse``; the
    number of steps taken (0: nothing done, the general loop runs)."""
    if ex.n_steps < 1 or not can_fuse(ex, active):
        return 0
    loop = _generate(ex, interrupts)
    ex.fused = True
    loop(ex.n_steps)
    return ex.n_steps


def _replay(c, t: float, h: float, exc: Exception, do_step_failed: bool) -> None:
    """Raise what the general path raises when ``c``'s fast step fails with ``exc`` at t (the
    worst status the FMU logged in the failed call kept: ``FMUComponent.step`` resets it)."""
    worst = c._worst_logged

    def failing(t_: float, h_: float) -> None:
        c._worst_logged = worst
        if do_step_failed:
            c._driver.failed(exc, t_)
        raise exc

    saved, c._fast_step = c._fast_step, failing
    try:
        step_untimed(c, t, h)
    finally:
        c._fast_step = saved


def _fmu_env(k: int, c, h: float, env: dict) -> None:
    """The ctypes objects of FMU ``k`` into the generated function's globals."""
    drv, ins, outs = c._driver, c._in_io, c._out_io
    drv._h, drv._c_h = h, c_double(h)  # what the fast step would have made
    env.update({f"c{k}": c, f"i{k}": c.inputs, f"o{k}": c.outputs, f"ds{k}": drv._do_step,
                f"hd{k}": drv._handle, f"ch{k}": drv._c_h})
    onames, _, oget, ohandle, ovrs, on, obuf, oname = outs._direct
    env.update({f"on{k}": onames, f"og{k}": oget, f"oh{k}": ohandle, f"ov{k}": ovrs,
                f"onn{k}": on, f"ob{k}": obuf, f"of{k}": oname})
    if ins.groups:
        inames, iget, iset, ihandle, ivrs, inn, ibuf, iname = ins._direct
        env.update({f"io{k}": ins, f"ig{k}": iget, f"is{k}": iset, f"ih{k}": ihandle,
                    f"iv{k}": ivrs, f"inn{k}": inn, f"ib{k}": ibuf, f"if{k}": iname})


def _fmu_code(k: int, c) -> list[str]:
    """The lines of one FMU's step (inside the loop, indented), as ``fast_step`` does it."""
    mark = getattr(c, "_call_mark", None)
    lines = []
    if mark is not None:
        lines += [f"hdr[{mark[1]}] = {mark[2]}"] + ([f"hdr[{mark[3]}] += 1"] if mark[3] is not None else [])
    lines.append(f"c{k}._worst_logged = 0")
    step = [f"st = ds{k}(hd{k}, c_double(t), ch{k}, 1)",
            f"if st > {_WARNING}:",
            f"    replay(c{k}, t, h, FMICallException(function='fmi2DoStep', status=st), True)",
            f"c{k}._time = t + h",
            f"st = og{k}(oh{k}, ov{k}, onn{k}, ob{k})",
            f"if st > {_WARNING}:",
            f"    replay(c{k}, t, h, FMICallException(function=of{k}, status=st), False)",
            f"o{k}.update(zip(on{k}, ob{k}))",
            f"s = sum(o{k}.values())",
            "if s - s != 0:",
            f"    check(c{k}, t)"]
    if not c._in_io.groups:
        return lines + step
    lines += [f"new = ig{k}(i{k})",
              "fast = True",
              f"if new != io{k}._last:",
              "    for x in new:",
              "        if type(x) is not float:",
              "            fast = False",
              "            break",
              "    else:",
              f"        ib{k}[:] = new",
              f"        st = is{k}(ih{k}, iv{k}, inn{k}, ib{k})",
              f"        if st > {_WARNING}:",
              f"            replay(c{k}, t, h, FMICallException(function=if{k}, status=st), False)",
              f"        io{k}._last = new",
              "if fast:"]
    return lines + ["    " + line for line in step] + ["else:", f"    step_untimed(c{k}, t, h)"]


def _route_code(ex, name: str, index: dict[str, int]) -> list[str]:
    """The routing into ``name`` as ``SystemStructure.route`` does it (plain destination)."""
    system, k = ex.system, index[name]
    lines = []
    for src, _, dvs in system._plans[name]:
        svs = [sv for dv, s, sv in system._routes[name] if s is src]
        lines += [f"i{k}[{dv!r}] = o{index[src.name]}[{sv!r}]" for dv, sv in zip(dvs, svs)]
    for m, (dv, f, off, src, sv) in enumerate(system._mapped[name]):
        lines.append(f"i{k}[{dv!r}] = {f!r} * o{index[src.name]}[{sv!r}] + {off!r}")
    return lines


def _generate(ex, interrupts):
    """The generated ``loop(n_steps)`` of ``ex`` (see the module docstring)."""
    from fmpy.fmi1 import FMICallException

    comps, alg = ex.components, ex.algorithm
    index = {name: k for k, name in enumerate(comps)}
    env = {"c_double": c_double, "FMICallException": FMICallException, "replay": _replay,
           "step_untimed": step_untimed, "Interrupted": Interrupted, "ex": ex, "alg": alg,
           "intr": interrupts, "t0": ex.t0, "h": ex.h,
           "check": lambda c, t: _check_outputs(c, t, "step")}
    for name, c in comps.items():
        _fmu_env(index[name], c, ex.h, env)
        if getattr(c, "_call_mark", None) is not None:
            env["hdr"] = c._call_mark[0]
    recs = [f"r{m}" for m in range(len(ex.observers))]
    env.update({r: obs.record for r, obs in zip(recs, ex.observers)})
    body = ["if intr.signum is not None:", "    raise Interrupted(intr.signum, t)",
            "row = {" + ", ".join(f"{n!r}: o{k}.copy()" for n, k in index.items()) + "}"]
    if type(alg) is Jacobi:
        for name in alg._routed:
            body += _route_code(ex, name, index)
        for name in alg.order:
            body += _fmu_code(index[name], comps[name])
    else:
        for name in alg.order:
            body += _route_code(ex, name, index) + _fmu_code(index[name], comps[name])
    body += [f"{r}(t, row)" for r in recs]
    code = ["def loop(n_steps):", "    n = 0", "    row = None", "    try:",
            "        for n in range(n_steps):", "            t = ex.time = t0 + n * h"]
    code += ["            " + line for line in body]
    code += ["    except BaseException:",
             "        ex.steps_done = n",
             "        alg._row, alg._due = row, alg._every",
             "        raise",
             "    ex.time = t0 + n_steps * h"]
    exec(compile("\n".join(code), "<cosim.master.fused_loop>", "exec"), env)
    return env["loop"]

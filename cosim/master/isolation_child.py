"""The child of ``cosim.master.isolation_group``: runs an ``Execution`` of the components it is sent and
writes every row into the shared ring (``python -m cosim.master.isolation_child FD MEMFD``).

Per row one generated function packs the time and the recorder's float columns into the ring
(one ``struct.pack_into`` into the shared mapping), counts the row in the header, and every ``NOTIFY`` rows
(or when the ring is full, or the parent asked to stop) calls ``RowSink.after``.  Each call of a
component (setup, initial outputs, step) is marked in the header first (its index, a call
count) when the parent watches a ``step_timeout`` or hosts several components, so that a crash
or a hang is reported for the component being called.
"""
from __future__ import annotations

import mmap
import os
import signal
import struct
import sys
import time
from multiprocessing.connection import Connection

from cosim.core.errors import InputError, Interrupted
from cosim.master.execution import Execution
from cosim.master.isolation import _die_with_parent
from cosim.master.isolation_group import _C, _CALLS, _COMP, _HEADER, _PHASE, _STOP, _W, _WAIT, NOTIFY, ROWS
from cosim.master.isolation_riders import adopt_paths, pack
from cosim.master.observers import _Layout


class RowSink:
    """The child's only observer: rows into the ring, the step timing kept for the summary."""

    def __init__(self, conn: Connection, header, shared, variables):
        #: the parent's channel, the shared header (int64 memoryview), the shared mapping
        self.conn, self.header, self.shared, self.variables = conn, header, shared, variables
        #: [last row's clock, largest interval between rows, first row's clock], s
        self.stamps = [float("inf"), 0.0, 0.0]

    def start(self, execution) -> None:
        layout = _Layout(execution.components, self.variables)
        comps = list(dict.fromkeys(c for c, _ in layout._float_src))
        local = {c: f"r{k}" for k, c in enumerate(comps)}
        values = ["t"] + [f"{local[c]}[{v!r}]" for c, v in layout._float_src]
        width = len(values)
        code = ["def record(t, row):"]
        code += [f"    r{k} = row[{c!r}]" for k, c in enumerate(comps)]
        code += ["    i = hdr[W]", f"    pack(shared, {_HEADER * 8} + (i % {ROWS}) * {width * 8}, "
                 f"{', '.join(values)})"]
        code += ["    i += 1", "    hdr[W] = i",
                 "    now = clock()", "    dt = now - st[0]", "    st[0] = now",
                 "    if dt > st[1]:", "        st[1] = dt",
                 "    if i == 1:", "        st[2] = now",
                 f"    if hdr[STOP] or not i % {NOTIFY} or i - hdr[C] >= {ROWS}:",
                 "        after(i, t)"]
        env = {"hdr": self.header, "shared": self.shared, "pack": struct.Struct(f"{width}d").pack_into,
               "st": self.stamps, "clock": time.perf_counter,
               "after": self.after, "W": _W, "C": _C, "STOP": _STOP}
        exec("\n".join(code), env)
        self.record = env["record"]

    def record(self, t: float, row) -> None:  # replaced at start
        raise RuntimeError("RowSink.record before start")

    def after(self, i: int, t: float) -> None:
        """Every NOTIFY rows: tell the parent; a full ring: wait for room; a stop: stop."""
        hdr = self.header
        if hdr[_STOP]:
            raise Interrupted(int(hdr[_STOP]), t)
        if i - hdr[_C] >= ROWS:
            hdr[_WAIT] = 1
            self.conn.send(("full",))
            self.conn.recv()
            hdr[_WAIT] = 0
        else:
            self.conn.send(("rows",))

    def finish(self, execution, summary) -> None:
        pass


def _mark(index: int, comp, header, count: bool) -> None:
    """Each call of ``comp`` that may hang or crash marks its index in the header (and counts
    the calls, for the parent's ``step_timeout`` watch, when ``count``)."""
    for attr in ("setup", "init_outputs", "step"):
        call = getattr(comp, attr)

        if count:
            def marked(*args, _call=call):
                header[_COMP] = index
                header[_CALLS] += 1
                return _call(*args)
        else:
            def marked(*args, _call=call):
                header[_COMP] = index
                return _call(*args)

        setattr(comp, attr, marked)
    # the same marks for the generated loop of an FMU-only system (``cosim.master.fused_loop``)
    comp._call_mark = (header, _COMP, index, _CALLS if count else None)


def _error(exc) -> tuple | None:
    if exc is None:
        return None
    return (type(exc).__name__, exc.component, exc.time, exc.reason, exc.phase)


def run(conn: Connection, spec: dict, header, shared) -> dict:
    """Run the spec's execution into the ring; the summary the parent takes over."""
    comps = spec["components"]
    timed = any(c.step_timeout is not None for c in comps.values())
    for i, c in enumerate(comps.values()):
        c.step_timeout = None  # the parent watches it; in here the hot path
        if timed or len(comps) > 1:
            _mark(i, c, header, timed)
    sink = RowSink(conn, header, shared, spec["variables"])
    ex = Execution(comps, spec["connections"], step=spec["step"], stop_time=spec["stop_time"],
                   start_time=spec["start_time"], algorithm=spec["algorithm"],
                   events=spec["events"], observers=[sink], rollback=spec["rollback"],
                   component_timing=spec["component_timing"])
    initialize = ex.algorithm.initialize

    def initialized(t0: float) -> None:
        initialize(t0)
        header[_PHASE] = 1

    ex.algorithm.initialize = initialized  # type: ignore[method-assign]
    try:
        s = ex.run()
    except InputError as exc:
        return {"input_error": str(exc)}
    first, last = sink.stamps[2], sink.stamps[0]
    riders = pack(comps, spec.get("riders", []))  # Python components in their end state
    return {"riders": riders, "error": _error(s.error), "terminated": s.terminated, "steps": s.steps,
            "end_time": s.end_time, "loop_start": ex._loop_start,
            "component_wall_time_s": s.component_wall_time_s,
            "timing": (first, last, int(header[_W]), sink.stamps[1])}


def main(argv: list[str]) -> None:
    """``python -m cosim.master.isolation_child FD MEMFD``."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _die_with_parent()
    conn, fd = Connection(int(argv[1])), int(argv[2])
    shared = mmap.mmap(fd, os.fstat(fd).st_size)
    os.close(fd)
    header = memoryview(shared)[:_HEADER * 8].cast("q")
    try:
        adopt_paths(conn.recv())   # the parent's sys.path, before the spec is unpickled
        spec = conn.recv()
    except (EOFError, OSError):
        return
    except Exception as exc:  # a component's module the child cannot import, say
        conn.send(("done", {"load_error": f"{type(exc).__name__}: {exc}"}))
        return
    try:
        done = run(conn, spec, header, shared)
        conn.send(("done", done))
    except (EOFError, OSError):  # the parent went away
        return
    # the components are terminated (Execution's end): nothing is left to clean up, and the
    # interpreter's own shutdown would only add to the run's teardown time
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


if __name__ == "__main__":
    main(sys.argv)

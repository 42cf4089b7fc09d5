"""The channel of ``cosim.master.isolation``: the child's loop, and the per-step calls through
shared memory with a one-byte wake-up instead of pickled messages.

The block is agreed at setup (``Layout``: the names of the component's real-valued inputs and
outputs, in order) and is a memfd (``os.memfd_create``: no name in /dev/shm, the kernel frees it
with the last process that maps it, however the run ends; elsewhere a file in the child's
temporary folder, removed with it).  Its words, native byte order, 8 bytes each:

    0            int64    the request's number (the parent counts its calls through the block)
    1, 2         float64  t, h (s; h = 0 for the initial outputs and leaving initialization)
    3 ...        float64  the real-valued inputs, in the layout's order
    then         int64    status: the number of the request the child answered
    then         float64  the real-valued outputs, in the layout's order

A request through the block ("step", "init_outputs", "end_initialization") is the words and one
byte on the wake-up pipe (the op); the child sets the inputs, calls the op, writes the outputs and
the status and answers ``DONE`` on the answer pipe (a pipe wakes the other process sooner than
the socket does).  Everything else goes as before, as a pickled message on the socket announced by
the byte ``MESSAGE``: other calls, a non-float value in a real-valued input slot, a change of an
input or output outside the layout (an integer, a Boolean, a string), and every answer that is
not a plain success (an error with its kind and message, a request to end the run, a value).
"""
from __future__ import annotations

import mmap
import os
import select
import struct
from typing import Any, Callable

from cosim.core.errors import ComponentError, InputError, StepDiscarded

#: the first byte of each request and answer (between a parent and a child using a block)
MESSAGE, DONE = b"m", b"k"
#: the calls that go through the block, by their request byte
OPS = {b"s": "step", b"i": "init_outputs", b"e": "end_initialization"}
_BYTES = {op: code for code, op in OPS.items()}
#: the calls that carry the component's inputs (pickled or through the block)
WITH_INPUTS = ("init_outputs", "end_initialization", "step", "setup")

#: the exceptions that travel back with their kind (any other: a RuntimeError naming it)
KINDS = {c.__name__: c for c in (StepDiscarded, InputError, ComponentError, NotImplementedError,
                                 KeyError, TypeError, ValueError, ArithmeticError, RuntimeError)}


def error_kind(exc: Exception) -> str:
    """The name ``exc`` travels under: the first of ``KINDS`` it is, else its own class's."""
    for cls in KINDS.values():
        if isinstance(exc, cls):
            return cls.__name__
    return type(exc).__name__


class Layout:
    """The block's real-valued inputs and outputs (names in order) and its structs; ``fmu``: the
    inputs are an FMU's Real ones (any ``float``, a numpy float64 too, goes as a C double: into
    the block), else only Python floats go into the block (a component sees what it was sent)."""

    def __init__(self, inputs: list[str], outputs: list[str], fmu: bool = False):
        self.inputs, self.outputs, self.fmu = list(inputs), list(outputs), fmu
        self.request = struct.Struct(f"=q{2 + len(inputs)}d")
        self.answer = struct.Struct(f"=q{len(outputs)}d")
        self.answer_at = self.request.size
        self.size = self.request.size + self.answer.size

    def __reduce__(self):  # sent to the child by its names (structs do not pickle)
        return Layout, (self.inputs, self.outputs, self.fmu)

    @classmethod
    def of(cls, comp) -> "Layout":
        """An FMU's Real inputs (``variable_kind``), or any component's float-valued inputs;
        its ``float_outputs``."""
        kind = getattr(comp, "variable_kind", None)

        def real(name: str, value: Any) -> bool:
            try:
                return kind(name) == "float" if callable(kind) else type(value) is float
            except KeyError:
                return False

        return cls([n for n, v in comp.inputs.items() if real(n, v)],
                   [n for n in comp.outputs if n in comp.float_outputs], callable(kind))


def _others(values: dict, names: set[str]) -> list:
    """The (kind, value) of the entries outside the layout: a change makes a pickled message."""
    return [(k, type(v), v) for k, v in values.items() if k not in names]


def _unchanged(values: dict, names: set[str], sent: list | None) -> bool:
    """Whether the entries of ``values`` outside the layout are those last ``sent``."""
    if sent is None:  # nothing sent yet
        return False
    return len(values) == len(names) if not sent else _others(values, names) == sent


def create_block(size: int, folder: str, name: str) -> tuple[mmap.mmap, int]:
    """A shared block of ``size`` bytes mapped in the parent and its file descriptor (for the
    child; the caller closes it): a memfd named ``name``, or where there is none the file
    ``folder/name``, removed with the child's temporary folder."""
    if hasattr(os, "memfd_create"):
        fd = os.memfd_create(name)
    else:
        fd = os.open(os.path.join(folder, name), os.O_RDWR | os.O_CREAT, 0o600)
    try:
        os.ftruncate(fd, size)
        return mmap.mmap(fd, size), fd
    except OSError:
        os.close(fd)
        raise


class ParentEnd:
    """The proxy's end: a call through the block when its inputs fit, else a pickled message."""

    def __init__(self, block: mmap.mmap, layout: Layout, wake: int, answers: int):
        self.block, self.layout, self.wake, self.answers = block, layout, wake, answers
        #: the socket's ``Connection`` (set once the child is started)
        self.conn: Any = None
        self._floats = set(layout.inputs)
        self._sent: list | None = None   # the inputs outside the layout, as last sent
        self._number = 0
        self._poll = select.poll()
        self._poll.register(answers, select.POLLIN)

    @classmethod
    def open(cls, layout: Layout, folder: str) -> tuple["ParentEnd", tuple[int, int, int]]:
        """The parent's end, and the descriptors the child takes (the caller closes them once
        it has started the child): the block, the wake-up pipe's reading end, the answer pipe's
        writing end."""
        block, memfd = create_block(layout.size, folder, "cosim-channel")
        (wake_r, wake_w), (answer_r, answer_w) = os.pipe(), os.pipe()
        return cls(block, layout, wake_w, answer_r), (memfd, wake_r, answer_w)

    def send(self, op: str, args: tuple, inputs: dict) -> bool:
        """Send the request; True when it went through the block."""
        code = _BYTES.get(op)
        if code is not None and _unchanged(inputs, self._floats, self._sent):
            values = [inputs[n] for n in self.layout.inputs]
            if all(isinstance(v, float) for v in values) if self.layout.fmu else \
                    all(type(v) is float for v in values):
                self._number += 1
                h = args[1] if op == "step" else 0.0
                self.layout.request.pack_into(self.block, 0, self._number, args[0], h, *values)
                os.write(self.wake, code)
                return True
        os.write(self.wake, MESSAGE)
        carried = inputs if op in WITH_INPUTS else None
        self.conn.send((op, carried, args))
        if carried is not None:
            self._sent = _others(inputs, self._floats)
        return False

    def ready(self, timeout: float | None) -> bool:
        """The answer is there within ``timeout`` s (None: the read blocks until it is)."""
        return timeout is None or bool(self._poll.poll(timeout * 1000.0))

    def receive(self, outputs: dict) -> bool:
        """Read the answer's byte: True when the outputs are in the block (then copied to
        ``outputs``), False when a pickled answer follows."""
        code = os.read(self.answers, 1)
        if code == DONE:
            status, *values = self.layout.answer.unpack_from(self.block, self.layout.answer_at)
            if status != self._number:
                raise OSError("the shared block is out of step")
            outputs.update(zip(self.layout.outputs, values))
            return True
        if code == MESSAGE:
            return False
        raise EOFError  # the child is gone (or the channel is broken)

    def close(self) -> None:
        """Close the block and the pipes (a child waiting for a request then ends)."""
        self.block.close()
        os.close(self.wake)
        os.close(self.answers)


class ChildEnd:
    """The child's end: reads a request (block or pickled), writes the answer."""

    def __init__(self, conn, fds: list[int], layout: Layout):
        """``fds``: the block, the wake-up pipe's reading end, the answer pipe's writing end."""
        memfd, self.wake, self.answers = fds
        self.conn, self.layout = conn, layout
        self.block = mmap.mmap(memfd, layout.size)
        os.close(memfd)
        self._floats = set(layout.outputs)
        self._sent: list | None = None   # the outputs outside the layout, as last sent
        self._number = 0                 # of the request read through the block; 0: pickled

    def receive(self) -> tuple:
        code = os.read(self.wake, 1)
        if not code:
            raise EOFError  # the parent is gone
        if code == MESSAGE:
            self._number = 0
            return self.conn.recv()
        number, t, h, *values = self.layout.request.unpack_from(self.block, 0)
        self._number, op = number, OPS[code]
        return op, dict(zip(self.layout.inputs, values)), ((t, h) if op == "step" else (t,))

    def answer(self, reply: tuple, outputs: dict) -> None:
        if self._number and reply[0] == "ok" and _unchanged(outputs, self._floats, self._sent):
            try:
                self.layout.answer.pack_into(self.block, self.layout.answer_at, self._number,
                                             *[outputs[n] for n in self.layout.outputs])
                os.write(self.answers, DONE)
                return
            except (KeyError, TypeError, struct.error):  # a value the block cannot hold
                pass
        os.write(self.answers, MESSAGE)
        self.conn.send(reply)
        if reply[0] in ("ok", "end"):
            self._sent = _others(outputs, self._floats)


def serve(conn, comp, end: ChildEnd | None = None) -> None:
    """The child's loop: one request, one answer, until "terminate" or a closed pipe."""
    states: dict[int, Any] = {}
    keys = iter(range(1 << 62))

    def save():
        key = next(keys)
        states[key] = comp.get_state()
        return key

    ops: dict[str, Callable[..., Any]] = {
        "setup": lambda t0: comp.setup(t0),
        "init_outputs": lambda t0: comp.init_outputs(t0),
        "end_initialization": lambda t0: comp.end_initialization(t0),
        "step": lambda t, h: comp.step(t, h),
        "set_parameter": lambda name, value: comp.set_parameter(name, value),
        "metrics": lambda: comp.metrics(),
        "get_state": save,
        "set_state": lambda key: comp.set_state(states[key]),
        "free_state": lambda key: comp.free_state(states.pop(key)),
        "set_input_derivatives": lambda d: comp.set_input_derivatives(d),
        "terminate": lambda: comp.terminate(),
    }
    while True:
        try:
            op, inputs, args = end.receive() if end is not None else conn.recv()
        except (EOFError, OSError):
            comp.terminate()
            return
        try:
            if inputs:
                comp.set_inputs(inputs)
            value = ops[op](*args)
            reply = ("ok", comp.outputs, value if op in ("metrics", "get_state") else None)
        except Exception as exc:  # sent back with its kind; the master decides what it means
            if getattr(exc, "ends_run", False):  # a request to end the run (e.g. an FMU's)
                reply = ("end", comp.outputs, (float(getattr(exc, "time")), str(exc)))
            else:
                reply = ("err", error_kind(exc), str(exc) or type(exc).__name__)
        if end is not None:
            end.answer(reply, comp.outputs)
        else:
            conn.send(reply)
        if op == "terminate":
            return

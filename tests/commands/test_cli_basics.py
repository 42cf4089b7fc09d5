"""CLI basics: ``cosim --version``, ``cosim`` alone, and a reader that closes the pipe early."""
from __future__ import annotations

import os
import subprocess
import sys
from importlib.metadata import version

from cosim.commands.cli import EXIT_BAD_INPUT, EXIT_PIPE_CLOSED, main


def test_version_prints_the_package_version(capsys):
    try:
        main(["--version"])
    except SystemExit as exc:  # argparse ends an action with SystemExit
        assert exc.code == 0
    out = capsys.readouterr().out
    assert out == f"cosim {version('cosim-adaptive')}\n"


def test_no_command_prints_the_usage_and_the_commands(capsys):
    assert main([]) == EXIT_BAD_INPUT
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith("usage: cosim")
    for verb in ("run", "sweep", "inspect", "regress"):
        assert verb in captured.err


#: the compiled pendulum (conftest's pendulum_fmu)
PENDULUM_FMU = "compiled"


def test_closed_pipe_ends_quietly(tmp_path, pendulum_fmu):
    """``cosim inspect X | head``: the reader goes away before cosim writes; no traceback, no
    'Broken pipe' message, exit code 128 + SIGPIPE."""
    env = {**os.environ, "COSIM_FMU_CACHE": os.environ.get("COSIM_FMU_CACHE", str(tmp_path))}
    fmu = pendulum_fmu
    p = subprocess.Popen([sys.executable, "-m", "cosim.commands.cli", "inspect", str(fmu)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    p.stdout.close()  # the reader is gone before the first line is written
    err = p.stderr.read().decode()
    assert p.wait(timeout=120) == EXIT_PIPE_CLOSED
    assert "Traceback" not in err and "Broken pipe" not in err and "BrokenPipe" not in err, err


def test_head_reads_the_first_lines(tmp_path, pendulum_fmu):
    """The same through a real shell pipe: head prints the header, cosim says nothing."""
    fmu = pendulum_fmu
    r = subprocess.run(f'"{sys.executable}" -m cosim.commands.cli inspect "{fmu}" | head -n 1',
                       shell=True, capture_output=True, text=True, timeout=120)
    assert r.stdout.startswith("Pendulum  (FMI 2.0")
    assert r.stderr == ""

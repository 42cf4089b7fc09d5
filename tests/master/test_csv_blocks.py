"""``cosim.master.csv_blocks``: results.csv blocks formatted by Arrow keep every digit (read back by
Python's own csv and float parsing), other types keep the csv module's form, and the writer
thread keeps the order and reports a failed write."""
from __future__ import annotations

import csv
import io
import math
import os
import random

import pytest

from cosim.master.csv_blocks import BlockWriter, format_block

SPECIAL = [0.0, -0.0, 1.0, 100.0, 0.1, 1e-7, 1e22, 5e-324, 1.7976931348623157e308,
           math.pi, -2.5e-300, math.inf, -math.inf]


def _read(data: bytes) -> list[list[str]]:
    return list(csv.reader(io.StringIO(data.decode(), newline="")))


def test_floats_round_trip_exactly_and_rows_end_in_crlf():
    rng = random.Random(3)
    floats = SPECIAL + [rng.uniform(-1, 1) * 10.0 ** rng.randint(-300, 300) for _ in range(3000)]
    ints = [rng.randint(-2**63, 2**63 - 1) for _ in floats]
    data = format_block([floats, ints, [math.nan] * len(floats)])
    assert data.count(b"\r\n") == len(floats) and data.endswith(b"\r\n")
    rows = _read(data)
    assert [float(r[0]) for r in rows] == floats
    assert [math.copysign(1, float(r[0])) for r in rows[:2]] == [1.0, -1.0]
    assert [int(r[1]) for r in rows] == ints  # integers exact, as integers
    assert all(math.isnan(float(r[2])) for r in rows)


@pytest.mark.parametrize("column", [
    [True, False],                 # Booleans are given as 1/0 by the recorder; kept as given here
    ["a,b", 'say "x"'],            # text: quoted, quotes doubled
    [2**70, 1],                    # beyond 64 bits: exact digits
    [1, 0.5],                      # integers and floats mixed: no rounding of the integer
])
def test_other_columns_take_the_csv_module_form(column):
    expected = io.StringIO()
    csv.writer(expected, quoting=csv.QUOTE_NONNUMERIC, lineterminator="\r\n").writerows(
        zip([0.25, 0.5], column))
    assert format_block([[0.25, 0.5], column]).decode() == expected.getvalue()


def test_the_writer_keeps_order_and_reports_a_failed_write(tmp_path):
    path = tmp_path / "rows.csv"
    fd = os.open(path, os.O_WRONLY | os.O_CREAT)
    writer = BlockWriter(fd)
    for k in range(50):
        writer.submit([[float(k)] * 3, [k] * 3])
    writer.close()
    os.close(fd)
    rows = _read(path.read_bytes())
    assert [int(r[1]) for r in rows] == [k for k in range(50) for _ in range(3)]

    fd = os.open(tmp_path / "ro.csv", os.O_RDONLY | os.O_CREAT)  # writes fail: EBADF
    writer = BlockWriter(fd)
    writer.submit([[1.0]])
    with pytest.raises(OSError):
        writer.drain()
    writer.close()
    os.close(fd)

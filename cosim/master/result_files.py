"""A run's rows in the files people analyse them with, and back.

``results.csv`` is always written, streamed during the run (every row up to a failure is on
disk).  ``[output] format`` adds files written from the same rows when the run ends:
- ``"parquet"``: ``results.parquet`` (Apache Parquet by pyarrow; one float64 column per recorded
  variable, "time" first; each column's unit in its field metadata ``unit``);
- ``"mat"``: ``results.mat``, the Dymola/OpenModelica result format 1.1 ("binTrans": ``Aclass``,
  ``name``, ``description``, ``dataInfo``, ``data_1``, ``data_2``, MATLAB 4 file), which Modelica
  tools' plotters (Dymola, OMEdit) and readers such as DyMat open, and ``scipy.io.loadmat``
  reads; the description of each variable holds its unit as ``[unit]``.

``read_results(path)`` reads a results.csv back into columns (name -> 1-D float array).
"""
from __future__ import annotations

from pathlib import Path
from typing import Mapping

import numpy as np

#: the formats ``[output] format`` accepts ("csv" is always written)
FORMATS = ("csv", "parquet", "mat")


def numeric_columns(series: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The columns that are numbers (booleans as 0/1), as float64; text columns are left out."""
    out = {}
    for name, values in series.items():
        try:
            out[name] = np.asarray(values).astype(float)
        except (TypeError, ValueError):
            continue
    return out


def write_parquet(series: Mapping[str, np.ndarray], path: Path,
                  units: Mapping[str, str] | None = None) -> Path:
    """``series`` (name -> 1-D array, "time" first) as a Parquet file at ``path``."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    units = dict(units or {})
    fields, arrays = [], []
    for name, values in series.items():
        a = np.asarray(values)
        arr = pa.array(a.astype(float) if a.dtype.kind in "biuf" else [str(v) for v in a])
        meta = {b"unit": units[name].encode()} if units.get(name) else None
        fields.append(pa.field(name, arr.type, metadata=meta))
        arrays.append(arr)
    pq.write_table(pa.Table.from_arrays(arrays, schema=pa.schema(fields)), str(path))
    return path


def _char_matrix(strings: list[str], transposed: bool) -> np.ndarray:
    """A MATLAB char matrix of ``strings`` padded with blanks (one string per row, or per column
    when ``transposed``)."""
    width = max([len(s) for s in strings] + [1])
    rows = np.array([list(s.ljust(width)) for s in strings], dtype="U1")
    return rows.T.copy() if transposed else rows


def write_mat(series: Mapping[str, np.ndarray], path: Path,
              units: Mapping[str, str] | None = None) -> Path:
    """``series`` (name -> 1-D array, "time" first) as a Dymola result file 1.1 (binTrans).

    data_1 holds the time at the first and last row (the parameter block every such file has);
    data_2 the trajectories, one row per variable, time first (binTrans: transposed);
    dataInfo[:, i] = (block, signed 1-based row, 0 = linear interpolation, -1 = no extrapolation).
    Text columns are left out."""
    import scipy.io

    units = dict(units or {})
    cols = numeric_columns(series)
    if "time" not in cols:
        raise ValueError("write_mat: the series has no 'time' column")
    names = ["time"] + [n for n in cols if n != "time"]
    time = cols["time"]
    t_ends = np.array([[time[0], time[-1]]]) if time.size else np.zeros((1, 2))
    data_2 = np.vstack([cols[n] for n in names]) if time.size else np.zeros((len(names), 0))
    info = np.zeros((4, len(names)), dtype=np.int32)
    info[:, 0] = (0, 1, 0, -1)                               # time: the abscissa
    for k in range(1, len(names)):
        info[:, k] = (2, k + 1, 0, -1)
    descriptions = [f"[{units[n]}]" if units.get(n) else "" for n in names]
    scipy.io.savemat(str(path), {
        "Aclass": _char_matrix(["Atrajectory", "1.1", "", "binTrans"], transposed=False),
        "name": _char_matrix(names, transposed=True),
        "description": _char_matrix(descriptions, transposed=True),
        "dataInfo": info,
        "data_1": t_ends,                                    # binTrans: one row per variable
        "data_2": data_2,
    }, format="4")
    return path


def write_formats(formats, series: Mapping[str, np.ndarray], out_dir: Path,
                  units: Mapping[str, str] | None = None) -> list[Path]:
    """The files of ``formats`` besides results.csv; returns their paths."""
    written = []
    if "parquet" in formats:
        written.append(write_parquet(series, out_dir / "results.parquet", units))
    if "mat" in formats:
        written.append(write_mat(series, out_dir / "results.mat", units))
    return written


def read_results(path: Path) -> dict[str, np.ndarray]:
    """The columns of a results.csv (name -> 1-D array; numbers as float64, others as text)."""
    import pyarrow.csv as pcsv

    table = pcsv.read_csv(str(path))
    out = {}
    for name in table.column_names:
        col = table.column(name).to_numpy(zero_copy_only=False)
        out[name] = col.astype(float) if col.dtype.kind in "biuf" else col
    return out

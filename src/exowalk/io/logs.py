"""Reading a log (``log.csv`` / ``log.parquet``): the one place that says what a log must hold.

Every command and figure that reads a simulate/run log reads it here (:func:`read_log` for a
folder, :func:`read_log_file` for a file, :func:`log_column_names` for its header). The rules,
the same for ``exowalk simulate``'s logs (:mod:`exowalk.sim.log`) and ``exowalk run``'s
(:mod:`exowalk.hardware.log`):

A torn last row is dropped, with one :class:`~exowalk.errors.ExowalkWarning` naming the file
and the line.
    Both writers end every row with a newline, so a last line without one was cut by a crash,
    a ``kill -9`` of the writer or a full disk (its last number may be cut short and still
    parse: ``0.2184191457`` -> ``0.21``); so is a last line with fewer fields than the
    header. Only the last line may be torn: anywhere else a short row is refused.
A file that cannot be a log is refused with an :class:`~exowalk.errors.ExowalkError` naming the
file (the CLI: one line, exit 2).
    An empty file; a header without data rows (or whose only row is torn); a row, not the
    torn last one, whose number of fields differs from the header's; a value that is not a
    number in a numeric column (every column but :data:`TEXT_COLUMNS`); a required column
    missing; a Parquet file pyarrow cannot read. The message names the line (``line 1`` is the
    header) and the column; in a Parquet log the data row (``row 1`` is the first).
No NaN is handed on as a measurement.
    The joint-state columns -- ``t`` and, per joint ``<j>`` (the suffixes of the ``q_<j>``
    columns), ``q_<j>``, ``dq_<j>``, ``tau_<j>`` -- must hold finite numbers: an empty field,
    ``nan`` or ``inf`` there is refused, naming line and column. One exception, by design: in
    a run log a non-finite ``q_<j>`` / ``dq_<j>`` is the drive's reading that tripped the
    supervisor, recorded as read, in a row whose ``fired`` column has the ``SENSOR_NAN`` bit
    (:data:`SENSOR_NAN_BIT`); :func:`unmeasured_rows` finds those rows, which the export and
    the animation leave out rather than hand on. The other columns may hold NaN on purpose (the ground
    columns ``cop_x``, ``grf_*`` in flight, ``trip_value`` with no trip, ``tau_cmd`` of a
    controller whose output tripped ``COMMAND_NAN``) and are passed on as read.

Required columns: those asked for (``columns=``), else ``t``, at least one ``q_<j>``, and of
``dq_<j>`` / ``tau_<j>`` either none or one per joint (every log the project writes has all;
a group with a joint missing is a broken header). ``require_joint_state=False`` waives them,
for a generic :class:`~exowalk.hardware.log.CycleLog` file.
"""

from __future__ import annotations

import io
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from exowalk.errors import ExowalkError, ExowalkWarning

#: columns of a run log that hold names, not numbers (``exowalk.hardware.loop.LOG_NAMES``)
TEXT_COLUMNS = frozenset({"phase", "safety", "trip", "trip_joint", "command"})
#: the bit of ``Trip.SENSOR_NAN`` (7) in a run log's ``fired`` column
SENSOR_NAN_BIT = 1 << 7
_JOINT_STATE = ("q", "dq", "tau")  # with t: the measured state of each joint
_SENSOR = ("q", "dq")  # what the supervisor's SENSOR_NAN trip is about


def log_path(folder: str | Path) -> Path:
    """The log file of a simulate/run folder: ``log.parquet`` if there, else ``log.csv``."""
    d = Path(folder)
    pq = d / "log.parquet"
    return pq if pq.exists() and not (d / "log.csv").exists() else d / "log.csv"


def joint_state_columns(names: Sequence[str]) -> list[str]:
    """Of the column ``names``, those that must hold finite numbers: ``t`` and the ``q_<j>``,
    ``dq_<j>``, ``tau_<j>`` of each joint ``<j>`` that has a ``q_<j>`` column, in ``names``' order."""
    joints = {c[2:] for c in names if c.startswith("q_")}
    want = {"t"} | {f"{p}_{j}" for p in _JOINT_STATE for j in joints}
    return [c for c in names if c in want]


def unmeasured_rows(df) -> np.ndarray:
    """The rows of a log read by :func:`read_log` whose ``q_<j>`` / ``dq_<j>`` are not all finite.

    Only a run log has such rows: the cycles in which the supervisor tripped on the drive's
    reading (``SENSOR_NAN``, the bit of ``fired``); any other non-finite joint state is refused
    by the reader.

    Returns
    -------
    numpy.ndarray of bool
        One per row of ``df``; True where a ``q_<j>`` or ``dq_<j>`` is NaN or infinite.
    """
    cols = [c for c in joint_state_columns(list(df.columns)) if c.split("_", 1)[0] in _SENSOR]
    if not cols:
        return np.zeros(len(df), dtype=bool)
    return ~np.isfinite(df[cols].to_numpy(dtype=float)).all(axis=1)


def row_label(path: str | Path, i: int) -> str:
    """Where data row ``i`` (0-based) of the log file ``path`` is, as the reader's errors say it:
    ``line i + 2`` of a CSV log (line 1 is the header), ``row i + 1`` of a Parquet log."""
    return f"row {i + 1}" if Path(path).suffix == ".parquet" else f"line {i + 2}"


def _required(names: Sequence[str]) -> list[str]:
    """What a log must hold, given its header ``names``: ``t``, a ``q_<j>``, and the ``dq_<j>`` /
    ``tau_<j>`` of every joint where the log has them for any."""
    have = set(names)
    joints = [c[2:] for c in names if c.startswith("q_")]
    if not joints:
        return ["t", "q_<joint>"]
    need = ["t"]
    for p in _JOINT_STATE:
        group = [f"{p}_{j}" for j in joints]
        if p == "q" or any(c in have for c in group):
            need += group
    return need


def _check_columns(path: Path, names: list[str], columns: list[str] | None, require: bool, where: str) -> None:
    have = set(names)
    need = list(columns) if columns is not None else (_required(names) if require else [])
    for c in need:
        if c not in have:
            raise ExowalkError(str(path), f"{where}: no column {c} (a log has t, q_<joint>, dq_<joint>, "
                                          "tau_<joint>, ...)")


def _first_bad(df, header: list[str], offset: int, unit: str, path: Path, text: frozenset[str]) -> None:
    """Refuse the first non-number in a numeric column and the first non-finite joint state
    (the joints: those of the file's ``header``); data row ``i`` (0-based) is ``unit`` ``i + offset``."""
    import pandas as pd
    from pandas.api.types import is_numeric_dtype

    worst: tuple[int, int, str] | None = None  # (row, column position, message)
    for pos, c in enumerate(df.columns):
        if c in text or is_numeric_dtype(df[c]):
            continue
        vals = df[c]
        bad = np.flatnonzero((pd.to_numeric(vals, errors="coerce").isna() & vals.notna()).to_numpy())
        if len(bad) and (worst is None or (bad[0], pos) < worst[:2]):
            worst = (int(bad[0]), pos, f"column {c}: {vals.iloc[bad[0]]!r} is not a number")
    if worst is None:
        sensor_ok = None
        if "fired" in df.columns:
            fired = np.nan_to_num(pd.to_numeric(df["fired"], errors="coerce").to_numpy(dtype=float))
            sensor_ok = (fired.astype(np.int64) & SENSOR_NAN_BIT) != 0
        cols = list(df.columns)
        for c in (c for c in joint_state_columns(header) if c in df.columns):
            a = df[c].to_numpy(dtype=float)
            bad_mask = ~np.isfinite(a)
            if sensor_ok is not None and c.split("_", 1)[0] in _SENSOR:
                bad_mask &= ~sensor_ok
            bad = np.flatnonzero(bad_mask)
            pos = cols.index(c)
            if len(bad) and (worst is None or (bad[0], pos) < worst[:2]):
                v = a[bad[0]]
                what = "is empty or NaN" if np.isnan(v) else f"is {v}"
                worst = (int(bad[0]), pos, f"column {c} {what}: a measured joint state must be a finite number")
    if worst is not None:
        raise ExowalkError(str(path), f"{unit} {worst[0] + offset}, {worst[2]}")


def _torn(raw: bytes, nf: int) -> tuple[int, int, str] | None:
    """(start byte, line number, why) of a torn last line of ``raw``, else None."""
    if not raw.endswith(b"\n"):
        start = raw.rfind(b"\n") + 1
        k = raw.count(b",", start) + 1
        why = f"{k} of {nf} fields, no newline at its end" if k < nf else "no newline at its end"
    else:
        start = raw.rfind(b"\n", 0, len(raw) - 1) + 1
        k = raw.count(b",", start) + 1 if raw[start:-1].strip() else 0
        if start == 0 or k >= nf:  # the header itself, or a complete last row
            return None
        why = f"{k} of {nf} fields"
    return start, raw.count(b"\n", 0, start) + 1, why


def _read_csv(path: Path, columns: list[str] | None, require: bool, text: frozenset[str]):
    import pandas as pd

    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ExowalkError(str(path), "no such file") from None
    except OSError as err:
        raise ExowalkError(str(path), f"cannot read it: {err.strerror}") from None
    if not raw or raw.isspace():
        raise ExowalkError(str(path), "is empty: no header, no rows (the run wrote nothing)")
    end = raw.find(b"\n")
    names = raw[: end if end >= 0 else len(raw)].decode("utf-8", "replace").rstrip("\r").split(",")
    nf = len(names)
    if any(not n.strip() for n in names) or len(set(names)) != nf:
        raise ExowalkError(str(path), "line 1: not a log's header (an empty or repeated column name)")
    _check_columns(path, names, columns, require, "line 1 (the header)")
    torn = _torn(raw, nf) if end >= 0 else None
    body = raw if torn is None else raw[: torn[0]]
    if end < 0 or body.count(b"\n") < 2:
        cut = f" (its only row, line {torn[1]}, is torn: {torn[2]})" if torn else ""
        raise ExowalkError(str(path), f"has a header but no data rows{cut}")
    rows = body.count(b"\n") - 1
    if body.count(b",") != (rows + 1) * (nf - 1):  # a row with another number of fields: find it
        for i, line in enumerate(body.split(b"\n")[:-1]):
            k = line.count(b",") + 1
            if k != nf:
                raise ExowalkError(str(path), f"line {i + 1} has {k} fields, the header {nf}")
    want = None
    if columns is not None:
        want = list(dict.fromkeys(list(columns) + (["fired"] if "fired" in names else [])))
    try:
        with warnings.catch_warnings():  # a column of garbage is refused below, not warned about
            warnings.simplefilter("ignore", pd.errors.DtypeWarning)
            df = pd.read_csv(io.BytesIO(body), usecols=want)
    except (pd.errors.ParserError, ValueError, UnicodeDecodeError) as err:  # quotes, bytes: not our writers'
        raise ExowalkError(str(path), f"not a readable CSV log ({str(err).splitlines()[0]})") from None
    _first_bad(df, names, 2, "line", path, text)
    if torn is not None:
        warnings.warn(ExowalkWarning(f"{path}: line {torn[1]}: dropped a torn last row ({torn[2]}): what a crash "
                                     "or a full disk leaves behind"), stacklevel=4)
    if columns is not None and "fired" not in columns and "fired" in df.columns:
        df = df.drop(columns="fired")
    return df[list(columns)] if columns is not None else df


def _parquet_error(path: Path, err: Exception) -> ExowalkError:
    first = (str(err).splitlines() or [type(err).__name__])[0]
    return ExowalkError(str(path), f"not a readable Parquet file ({first})")


def _read_parquet(path: Path, columns: list[str] | None, require: bool, text: frozenset[str]):
    import pyarrow as pa
    import pyarrow.parquet as pq
    from pandas.api.types import is_numeric_dtype

    try:
        if path.stat().st_size == 0:
            raise ExowalkError(str(path), "is empty: no schema, no rows (the run wrote nothing)")
        pf = pq.ParquetFile(path)
        names = list(pf.schema_arrow.names)
        _check_columns(path, names, columns, require, "its schema")
        want = None
        if columns is not None:
            want = list(dict.fromkeys(list(columns) + (["fired"] if "fired" in names else [])))
        df = pf.read(columns=want).to_pandas()
    except FileNotFoundError:
        raise ExowalkError(str(path), "no such file") from None
    except (pa.ArrowException, OSError) as err:
        raise _parquet_error(path, err) from None
    if len(df) == 0:
        raise ExowalkError(str(path), "has a schema but no data rows")
    for c in df.columns:
        if c not in text and not is_numeric_dtype(df[c]):
            raise ExowalkError(str(path), f"column {c} is not numeric ({pf.schema_arrow.field(c).type})")
    _first_bad(df, names, 1, "row", path, text)
    if columns is not None and "fired" not in columns and "fired" in df.columns:
        df = df.drop(columns="fired")
    return df[list(columns)] if columns is not None else df


def read_log_file(path: str | Path, columns: Sequence[str] | None = None, *, require_joint_state: bool = True,
                  text_columns: frozenset[str] = TEXT_COLUMNS):
    """A log file (``.parquet``, else CSV) as a pandas DataFrame, by the module's rules.

    Parameters
    ----------
    path : str or Path
        ``log.csv`` (any other name is read as CSV) or ``log.parquet``.
    columns : sequence of str, optional
        Read only these (in this order); each must be there. Default: every column.
    require_joint_state : bool
        Without ``columns``: the file must hold ``t``, a ``q_<j>``, and ``dq_<j>`` / ``tau_<j>``
        for every joint or for none. False: no column is required (the other rules still hold).
    text_columns : frozenset of str
        Columns that hold names; every other one must hold numbers.

    Returns
    -------
    pandas.DataFrame
        One row per complete data row of the file (a torn last CSV row dropped, with an
        :class:`~exowalk.errors.ExowalkWarning`).

    Raises
    ------
    ExowalkError
        Naming the file, the line (CSV) or row (Parquet) and the column: see the module doc.
    """
    p = Path(path)
    cols = list(columns) if columns is not None else None
    reader = _read_parquet if p.suffix == ".parquet" else _read_csv
    return reader(p, cols, require_joint_state, frozenset(text_columns))


def read_log(folder: str | Path, columns: Sequence[str] | None = None):
    """The log of a simulate/run folder (``log.csv``, or ``log.parquet`` when only it is there)
    as a pandas DataFrame, by the module's rules; ``columns`` limits what is read.

    Raises
    ------
    ExowalkError
        If the folder holds no log, or the log breaks a rule (:func:`read_log_file`).
    """
    p = log_path(folder)
    if not p.exists():
        raise ExowalkError(str(folder), "holds no log.csv or log.parquet")
    return read_log_file(p, columns)


def log_column_names(folder: str | Path) -> list[str]:
    """The columns of a folder's log (the CSV header, or the Parquet schema), without reading its rows.

    Raises
    ------
    ExowalkError
        If the folder holds no log, the CSV is empty or the Parquet file unreadable.
    """
    p = log_path(folder)
    if not p.exists():
        raise ExowalkError(str(folder), "holds no log.csv or log.parquet")
    if p.suffix == ".parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq

        try:
            return list(pq.read_schema(p).names)
        except (pa.ArrowException, OSError) as err:
            raise _parquet_error(p, err) from None
    with open(p, "rb") as f:
        head = f.readline().decode("utf-8", "replace").rstrip("\r\n")
    if not head.strip():
        raise ExowalkError(str(p), "is empty: no header, no rows (the run wrote nothing)")
    return head.split(",")

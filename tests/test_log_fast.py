"""The fast log writer: byte-identical to pandas' ``to_csv(float_format="%.10g")``; the Parquet
log holds the same columns and values as the CSV log."""

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from exowalk.config import ExowalkConfig
from exowalk.control.registry import make_controller
from exowalk.io.tables import format_rows, read_log, write_csv
from exowalk.planning import plan_gait
from exowalk.sim.log import log_frame
from exowalk.sim.loop import simulate
from exowalk.studies.simulation import write_walk as write_log

CFG = ExowalkConfig()
TRAJ = plan_gait(CFG).trajectory


def pandas_csv(cols: dict, path):
    pd.DataFrame(cols).to_csv(path, index=False, float_format="%.10g")
    return path.read_bytes()


@pytest.fixture(scope="module")
def arc_log():
    return simulate(CFG, make_controller("arc", CFG, TRAJ), TRAJ, duration=0.6, seed=1)


def test_log_csv_bytes_equal_the_pandas_writer(arc_log, tmp_path):
    path, _ = write_log(arc_log, tmp_path / "new")
    assert path.name == "log.csv"
    old = pandas_csv(dict(log_frame(arc_log)), tmp_path / "old.csv")
    assert path.read_bytes() == old
    back = pd.read_csv(path)
    ref = log_frame(arc_log)
    assert list(back.columns) == list(ref.columns) and {"phi_lhp", "qhat2_rkp"} <= set(back.columns)
    assert np.allclose(back.to_numpy(float), ref.to_numpy(float), rtol=1e-9, atol=0)


def test_parquet_log_equals_the_csv_log(arc_log, tmp_path):
    pq, _ = write_log(arc_log, tmp_path / "pq", fmt="parquet")
    assert pq.name == "log.parquet" and not (tmp_path / "pq" / "log.csv").exists()
    csv, _ = write_log(arc_log, tmp_path / "csv")
    a, b = pd.read_parquet(pq), pd.read_csv(csv)
    assert list(a.columns) == list(b.columns) and len(a) == len(b)
    # Parquet holds the float64 values exactly; the CSV their 10 significant digits.
    assert np.array_equal(a.to_numpy(float), log_frame(arc_log).to_numpy(float))
    assert np.allclose(a.to_numpy(float), b.to_numpy(float), rtol=5e-10, atol=0)
    assert np.array_equal(read_log(tmp_path / "pq", ["t", "q_lhp"]).to_numpy(), a[["t", "q_lhp"]].to_numpy())


def test_rewrite_in_another_format_removes_the_stale_log(arc_log, tmp_path):
    write_log(arc_log, tmp_path, fmt="both")
    assert (tmp_path / "log.csv").exists() and (tmp_path / "log.parquet").exists()
    write_log(arc_log, tmp_path, fmt="parquet")
    assert not (tmp_path / "log.csv").exists()


floats = st.floats(allow_nan=True, allow_infinity=True, width=64)


@settings(max_examples=60, deadline=None)
@given(f=hnp.arrays(np.float64, st.integers(1, 40), elements=floats),
       i=st.integers(-2**62, 2**62), b=st.booleans())
def test_any_values_format_as_pandas_does(f, i, b, tmp_path_factory):
    d = tmp_path_factory.mktemp("fmt")
    n = len(f)
    cols = {"x": f, "y": f[::-1] * 1e-300, "k": np.full(n, i, dtype=np.int64), "flag": np.full(n, b)}
    write_csv(cols, d / "new.csv")
    assert (d / "new.csv").read_bytes() == pandas_csv(cols, d / "old.csv")


@settings(max_examples=80, deadline=None)
@given(f=hnp.arrays(np.float64, st.tuples(st.integers(1, 30), st.integers(1, 5)), elements=floats))
def test_float_tables_format_as_pandas_does(f, tmp_path_factory):
    """All-float tables take the numba formatter: the same bytes as pandas (Python's %)."""
    d = tmp_path_factory.mktemp("fmtf")
    cols = {f"c{j}": f[:, j].copy() for j in range(f.shape[1])}
    write_csv(cols, d / "new.csv")
    assert (d / "new.csv").read_bytes() == pandas_csv(cols, d / "old.csv")


def test_numba_formatter_on_ties_extremes_and_signed_zero():
    """Exact and near ties of the 10th digit, |x| beyond the exact powers of ten, -0, inf, NaN."""
    from exowalk.io._format import Formatter

    rng = np.random.default_rng(0)
    blocks = [
        (rng.integers(1, 10**10, (300, 3)) + 0.5).astype(float),  # exact ties, fixed notation
        (rng.integers(10**9, 10**10, (300, 3)) * 10 + 5).astype(float),  # exact ties, e+10
        np.nextafter(np.full((300, 3), 0.5), 1) * 10.0 ** rng.integers(-12, 12, (300, 3)),
        rng.standard_normal((300, 3)) * 10.0 ** rng.integers(-320, 300, (300, 3)),
        np.array([[0.0, -0.0, np.inf], [-np.inf, np.nan, 5e-324], [1.7976931348623157e308, 9999999999.5, 1e-5],
                  [9.9999999995e-5, 0.99999999995, 123456789012.0]]),
    ]
    for b in blocks:
        b = np.ascontiguousarray(b)
        want = "".join(",".join("" if v != v else "%.10g" % v for v in row) + "\n"  # noqa: UP031
                       for row in b.tolist()).encode()
        assert Formatter(*b.shape)(b) == want


def test_block_formatting_matches_per_value_percent():
    x = np.array([0.0, -0.0, 1e-5, 123456789012.0, 1 / 3, -2.5e-310, 7.0])
    assert format_rows([x], 0, len(x)) == "".join("%.10g\n" % v for v in x)  # noqa: UP031 - the contract is %


def test_cli_log_format_parquet_draws_the_figures_from_it(tmp_path, capsys):
    from exowalk.cli import main

    with pytest.raises(SystemExit) as e:
        main(["simulate", "--controller", "pd", "--duration", "0.3", "--log-format", "parquet", "--out", str(tmp_path)])
    assert e.value.code == 0
    assert (tmp_path / "log.parquet").exists() and not (tmp_path / "log.csv").exists()
    assert (tmp_path / "fig7_pd.png").exists() and len(pd.read_parquet(tmp_path / "log.parquet")) == 300
    with pytest.raises(SystemExit) as e:
        main(["simulate", "--duration", "0.3", "--log-format", "hdf5", "--out", str(tmp_path)])
    assert e.value.code == 2 and "--log-format" in capsys.readouterr().err

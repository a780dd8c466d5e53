"""`coop.sweep` is `coop sweep`: the same table, to the bit."""

import csv
import math

import numpy as np

import coop


def sweep_file(tmp_path, base):
    s = tmp_path / "sweep.toml"
    s.write_text(
        f'base = "{base}"\n'
        "[[parameter]]\n"
        'path = "edges[0].gain"\n'
        "values = [[4.0, 4.0], [1.0e7, 1.0e7], [8.0, 8.0]]\n"
        "[[parameter]]\n"
        'path = "seed"\n'
        "values = [1, 2]\n"
    )
    return s


def test_the_table_equals_coop_sweep_s_csv(coop_cli, tmp_path, point_masses):
    s = sweep_file(tmp_path, point_masses)
    table = coop.sweep(s, threads=2)
    out = tmp_path / "out"
    res = coop_cli("sweep", str(s), "--out", str(out), "-q")
    assert res.returncode == 0, res.stderr
    csv_files = list(out.glob("*.csv"))
    assert len(csv_files) == 1, csv_files
    with open(csv_files[0], newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 6
    assert list(table) == list(rows[0])
    for name, column in table.items():
        if name == "wall_time_s":  # the one column that measures the machine
            continue
        cells = [r[name] for r in rows]
        if isinstance(column, np.ndarray) and column.dtype.kind == "f":
            want = np.array([float(c) if c != "" else math.nan for c in cells])
            np.testing.assert_array_equal(column, want, err_msg=name)
        elif isinstance(column, np.ndarray):
            assert column.tolist() == [int(c) for c in cells], name
        else:
            assert column == cells, name
    # The diverging runs are rows, not an exception.
    assert "diverged" in table["status"]


def test_the_table_as_a_dataframe_when_pandas_is_there(tmp_path, point_masses):
    try:
        import pandas  # noqa: F401
    except ImportError:
        import pytest

        pytest.skip("pandas is not installed")
    df = coop.sweep(sweep_file(tmp_path, point_masses), dataframe=True)
    assert len(df) == 6

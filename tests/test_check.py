import csv
import subprocess
import sys

import pytest

from eelpipe.check import TOLERANCES, compare

COLS = ["case_id", "E_Pa", "speed_BL_per_s", "efficiency", "traveling_index", "status"]
ROWS = [
    ["E100000_D0.01_f1_mu3000_N40_water", "100000", "0.25", "0.65", "0.70", "ok"],
    ["E2000_D0.18_f1_mu3000_N40_water", "2000", "nan", "nan", "nan", "buckled"],
]


def _write(path, rows, cols=COLS):
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        w.writerows(rows)
    return path


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "eelpipe.cli", "check", *args],
                          capture_output=True, text=True, check=False)


def test_identical_tables_pass(tmp_path):
    g = _write(tmp_path / "g.csv", ROWS)
    r = _write(tmp_path / "r.csv", ROWS)
    assert compare(r, g) == []
    out = _cli(str(r), "--against", str(g))
    assert out.returncode == 0 and "within tolerance" in out.stdout


def test_perturbed_metric_fails_naming_case_and_metric(tmp_path):
    g = _write(tmp_path / "g.csv", ROWS)
    rtol = TOLERANCES["speed_BL_per_s"][0]
    bad = [row[:] for row in ROWS]
    bad[0][2] = repr(0.25 * (1 + 3 * rtol))          # beyond tolerance
    r = _write(tmp_path / "r.csv", bad)
    out = _cli(str(r), "--against", str(g))
    assert out.returncode == 1
    assert "E100000_D0.01_f1_mu3000_N40_water" in out.stdout and "speed_BL_per_s" in out.stdout
    # within tolerance passes
    ok = [row[:] for row in ROWS]
    ok[0][2] = repr(0.25 * (1 + 0.5 * rtol))
    assert compare(_write(tmp_path / "ok.csv", ok), g) == []


@pytest.mark.parametrize("change", ["missing", "extra", "status", "nan"])
def test_structural_changes_fail(tmp_path, change):
    g = _write(tmp_path / "g.csv", ROWS)
    rows = [row[:] for row in ROWS]
    if change == "missing":
        rows = rows[:1]
    elif change == "extra":
        rows.append(["E1e+06_D0.01_f1_mu3000_N40_water", "1e6", "0.1", "0.6", "0.5", "ok"])
    elif change == "status":
        rows[1][5] = "diverged"
    else:
        rows[0][3] = "nan"
    diffs = compare(_write(tmp_path / "r.csv", rows), g)
    assert diffs
    assert _cli(str(tmp_path / "r.csv"), "--against", str(g)).returncode == 1


def test_update_accepts_and_prints(tmp_path):
    g = _write(tmp_path / "g.csv", ROWS)
    bad = [row[:] for row in ROWS]
    bad[0][2] = "0.3"
    r = _write(tmp_path / "r.csv", bad)
    out = _cli(str(r), "--against", str(g), "--update")
    assert out.returncode == 0 and "speed_BL_per_s" in out.stdout
    assert _cli(str(r), "--against", str(g)).returncode == 0
    assert _cli(str(tmp_path / "nope.csv"), "--against", str(g)).returncode == 2

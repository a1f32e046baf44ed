"""metrics_at (dwqpp/training/curve.py) and recipes/compare_runs.py on hand-made metrics.csv files."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import pytest

from dwqpp.training.curve import metrics_at

ROOT = Path(__file__).resolve().parents[2]
KEYS = ("reward_per_step", "track_err_xy", "episode_length", "terrain_level", "falls")


def _run(folder: Path, n: int, scale: float) -> Path:
    folder.mkdir()
    with (folder / "metrics.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=("iteration", *KEYS))
        w.writeheader()
        for i in range(1, n + 1):
            w.writerow({"iteration": i, **{k: scale * i for k in KEYS}})
    return folder


def test_metrics_at_is_the_window_mean(tmp_path: Path) -> None:
    run = _run(tmp_path / "a", 30, 1.0)
    out = metrics_at(run / "metrics.csv", 20, ("falls",), window=4)
    assert out["falls"] == pytest.approx((17 + 18 + 19 + 20) / 4)
    with pytest.raises(ValueError, match="ending at 40"):
        metrics_at(run / "metrics.csv", 40, ("falls",), window=4)
    with pytest.raises(ValueError, match="no column"):
        metrics_at(run / "metrics.csv", 20, ("nope",), window=4)


def test_compare_runs_reads_each_group_at_its_own_iteration(tmp_path: Path) -> None:
    a0, a1 = _run(tmp_path / "a0", 100, 1.0), _run(tmp_path / "a1", 100, 3.0)
    b0 = _run(tmp_path / "b0", 100, 1.0)
    res = subprocess.run([sys.executable, str(ROOT / "recipes" / "compare_runs.py"), "--group", "a", str(a0), str(a1),
                          "--s-per-iteration", "6", "--group", "b", str(b0), "--s-per-iteration", "3",
                          "--minutes", "5", "--window", "1"], capture_output=True, text=True, cwd=ROOT, check=True)
    lines = res.stdout.splitlines()
    a_line = next(line for line in lines if line.split()[1] == "a")
    b_line = next(line for line in lines if line.split()[1] == "b")
    assert a_line.split()[2] == "50" and b_line.split()[2] == "100"      # 300 s / 6 s and 300 s / 3 s
    assert a_line.split()[3] == "100.0000"                               # mean of 50 and 150
    assert "[ 50.0000, 150.0000]" in a_line
    bad = subprocess.run([sys.executable, str(ROOT / "recipes" / "compare_runs.py"), "--group", "a", str(tmp_path),
                          "--s-per-iteration", "6"], capture_output=True, text=True, cwd=ROOT)
    assert bad.returncode != 0 and "no metrics.csv" in bad.stderr


def test_compare_runs_at_equal_iterations_and_chosen_keys(tmp_path: Path) -> None:
    a0, b0 = _run(tmp_path / "a0", 100, 1.0), _run(tmp_path / "b0", 100, 2.0)
    script = str(ROOT / "recipes" / "compare_runs.py")
    res = subprocess.run([sys.executable, script, "--group", "a", str(a0), "--group", "b", str(b0), "--iterations",
                          "40", "--keys", "falls", "--window", "2"], capture_output=True, text=True, cwd=ROOT,
                         check=True)
    rows = {line.split()[1]: line.split() for line in res.stdout.splitlines()[1:]}
    assert rows["a"][2] == rows["b"][2] == "40"
    assert rows["a"][3] == "39.5000" and rows["b"][3] == "79.0000"       # mean of iterations 39 and 40
    assert "falls" in res.stdout.splitlines()[0] and "terrain_level" not in res.stdout.splitlines()[0]
    bad = subprocess.run([sys.executable, script, "--group", "a", str(a0), "--iterations", "40",
                          "--s-per-iteration", "6"], capture_output=True, text=True, cwd=ROOT)
    assert bad.returncode != 0 and "leave out --s-per-iteration" in bad.stderr

"""Every recipe runs for a tiny budget; a killed run resumes from its last checkpoint."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

ROOT = Path(__file__).resolve().parents[1]
TINY = ["--preset", "smoke", "--env.num-envs", "32", "--ppo.steps-per-env", "16", "--torch-threads", "1",
        "--env.nthread", "1"]


def run(script: str, *args: str, timeout: float = 600) -> subprocess.CompletedProcess:
    env = dict(os.environ, MUJOCO_GL="egl", PYTHONUNBUFFERED="1")
    return subprocess.run([sys.executable, str(ROOT / "recipes" / script), *args], capture_output=True, text=True,
                          timeout=timeout, env=env, cwd=ROOT, check=False)


def metrics(out: Path) -> list[dict[str, float]]:
    with (out / "metrics.csv").open() as f:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]


@pytest.mark.parametrize(("script", "extra"), [("dreamwaqpp.py", []), ("dreamwaq.py", ["--ablation", "blind"]),
                                              ("dreamwaq.py", ["--ablation", "no_fusion"])])
def test_recipe_tiny_budget_finite_losses(tmp_path: Path, script: str, extra: list[str]) -> None:
    out = tmp_path / "run"
    res = run(script, *extra, *TINY, "--iterations", "3", "--out-dir", str(out))
    assert res.returncode == 0, res.stderr[-3000:]
    rows = metrics(out)
    assert [int(r["iteration"]) for r in rows] == [1, 2, 3]
    for r in rows:
        for k, v in r.items():
            if k.startswith("loss_") and v == v:                        # present (not NaN = absent) ...
                assert abs(v) < 1e6, (k, v)                              # ... and finite
        assert r["skipped_updates"] == 0
    ckpt = torch.load(out / "checkpoint.pt", weights_only=False)
    assert ckpt["iteration"] == 3


def test_tiny_budget_learns_measurably(tmp_path: Path) -> None:
    """12 iterations of 64 robots on flat ground: the estimator (Eq. 6) and the o_{t+1} decoder (Eq. 8) improve.

    The training reward itself does not rise measurably within such a budget (README: learning curve), so it is
    not what this test asserts.
    """
    out = tmp_path / "learn"
    res = run("dreamwaq.py", "--ablation", "blind", "--preset", "smoke", "--env.num-envs", "64", "--iterations", "12",
              "--torch-threads", "1", "--env.terrain.tile-types", "flat", "--env.terrain.proportions", "1.0",
              "--env.no-curriculum", "--out-dir", str(out))
    assert res.returncode == 0, res.stderr[-3000:]
    rows = metrics(out)
    est = [r["loss_estimation"] for r in rows]
    recon = [r["recon_p"] for r in rows]
    assert sum(est[-3:]) / 3 < 0.5 * est[0], f"estimation loss {est}"
    assert sum(recon[-3:]) / 3 < 0.95 * recon[0], f"o_t+1 reconstruction {recon}"


def test_killed_run_resumes_from_its_last_checkpoint(tmp_path: Path) -> None:
    out = tmp_path / "resume"
    args = [*TINY, "--iterations", "6", "--checkpoint-every", "2", "--out-dir", str(out)]
    env = dict(os.environ, MUJOCO_GL="egl")
    proc = subprocess.Popen([sys.executable, str(ROOT / "recipes" / "dreamwaqpp.py"), *args], cwd=ROOT, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ckpt = out / "checkpoint.pt"
    deadline = time.time() + 300
    saved = None
    while time.time() < deadline:
        if ckpt.exists():
            try:
                saved = torch.load(ckpt, weights_only=False)
            except (EOFError, RuntimeError):                       # never: the write is atomic; retry anyway
                saved = None
            if saved is not None and saved["iteration"] >= 2:
                break
        time.sleep(0.2)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert saved is not None and 2 <= saved["iteration"] < 6, "no mid-run checkpoint before the kill"
    k = saved["iteration"]
    res = run("dreamwaqpp.py", *args, "--resume")
    assert res.returncode == 0, res.stderr[-3000:]
    final = torch.load(ckpt, weights_only=False)
    assert final["iteration"] == 6
    its = [int(r["iteration"]) for r in metrics(out)]
    assert its[-(6 - k):] == list(range(k + 1, 7))                   # the resumed run continued at k + 1
    assert final["reward_curriculum"]["iteration"].item() == 6       # the Eq. 15 schedule kept counting
    assert final["frames"] == 6 * 32 * 16

"""Every recipe runs for a tiny budget; a killed run resumes from its last checkpoint."""

from __future__ import annotations

import csv
import json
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
    init_std = ckpt["config"]["actor_critic"]["init_std"]
    assert abs(rows[0]["action_std"] - init_std) < 1e-6        # the first rollout acts with the initial std


def test_tiny_budget_learns_measurably(tmp_path: Path) -> None:
    """20 iterations of 128 robots on flat ground: the training reward rises, the estimator (Eq. 6) and the o_{t+1}
    decoder (Eq. 8) improve. (Within such a budget the reward rises because the action noise and its costs shrink,
    not because the robot already walks: docs/experiments.md.)
    """
    out = tmp_path / "learn"
    res = run("dreamwaq.py", "--ablation", "blind", "--preset", "smoke", "--env.num-envs", "128", "--iterations", "20",
              "--ppo.steps-per-env", "24", "--ppo.desired-kl", "0", "--torch-threads", "1",
              "--env.terrain.tile-types", "flat", "--env.terrain.proportions", "1.0",
              "--env.no-curriculum", "--out-dir", str(out))
    assert res.returncode == 0, res.stderr[-3000:]
    rows = metrics(out)
    rew = [r["reward_per_step"] for r in rows]
    first = sum(rew[:3]) / 3
    # best 3-iteration window after the start: once a gait appears, early falls (-1 each) make the curve dip again
    best = max(sum(rew[i:i + 3]) / 3 for i in range(5, len(rew) - 2))
    assert best > first + 0.2 * abs(first), f"training reward per step {rew}"
    est = [r["loss_estimation"] for r in rows]
    recon = [r["recon_p"] for r in rows]
    # the robots speed up during the run (a harder target), so the estimator is compared over the whole run
    assert sum(est[5:]) / len(est[5:]) < 0.6 * est[0], f"estimation loss {est}"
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
    assert its == list(range(1, 7))                                  # rows logged after the checkpoint: gone
    assert final["reward_curriculum"]["iteration"].item() == 6       # the Eq. 15 schedule kept counting
    assert final["frames"] == 6 * 32 * 16
    prev = torch.load(out / "checkpoint.prev.pt", weights_only=False)   # kept for a rollback
    assert prev["iteration"] == 4


@pytest.fixture(scope="module")
def tiny_checkpoint(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("tiny")
    res = run("dreamwaqpp.py", *TINY, "--iterations", "1", "--out-dir", str(out))
    assert res.returncode == 0, res.stderr[-3000:]
    return out / "checkpoint.pt"


def test_export_onnx_reproduces_pytorch(tiny_checkpoint: Path, tmp_path: Path) -> None:
    res = run("export.py", str(tiny_checkpoint), "--out-dir", str(tmp_path), "--tolerance", "1e-5")
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    assert {p.name for p in tmp_path.iterdir()} >= {"policy.pt", "policy.onnx", "contract.json"}
    import json

    assert json.loads((tmp_path / "contract.json").read_text())["weights"] == "raw"   # which weights it holds
    err = float(res.stdout.split("max |difference| (action, v_hat) = ")[1].split()[0])
    assert err < 1e-5
    scripted = torch.jit.load(str(tmp_path / "policy.pt"))
    action, v_hat = scripted(torch.zeros(2, 45), torch.zeros(2, 5, 45), torch.zeros(2, 80, 3),
                             torch.ones(2, 80, dtype=torch.bool))
    assert action.shape == (2, 12) and v_hat.shape == (2, 3)
    c = json.loads((tmp_path / "contract.json").read_text())
    assert c["schema_version"] == 2 and list(c["outputs"]) == ["action", "v_hat"]
    assert len(c["exteroception"]["sensor_pose_in_body"]) == 7
    assert len(c["exteroception"]["ray_directions_in_sensor_frame"]) == c["exteroception"]["points_per_scan"]


def test_recorded_inputs_are_the_policys_own(tiny_checkpoint: Path) -> None:
    """The ONNX check's inputs are what the checkpoint's policy read on the stairs: the deployed path's actions."""
    from dwqpp.evaluation.recorded import recorded_inputs
    from dwqpp.training.checkpoint import load_policy_state
    from dwqpp.training.export import deployed_policy

    state, cfg = load_policy_state(tiny_checkpoint)
    inputs, actions = recorded_inputs(cfg, state, num_robots=2, seconds=0.4, every=5, return_actions=True)
    assert [x.shape[0] for x in inputs] == [8] * 4 and actions.shape == (8, 12)       # 2 robots x 4 samples
    assert inputs[3].dtype == torch.bool and all(torch.isfinite(x).all() for x in inputs[:3])
    with torch.no_grad():
        torch.testing.assert_close(deployed_policy(cfg, state)(*inputs), actions, atol=1e-5, rtol=1e-5)
    res = run("export.py", str(tiny_checkpoint), "--check-robots", "0")
    assert res.returncode != 0 and "--check-robots must be in [1, 4096], got 0" in res.stderr


def test_play_writes_a_rerun_recording(tiny_checkpoint: Path, tmp_path: Path) -> None:
    rrd = tmp_path / "play.rrd"
    res = run("play.py", str(tiny_checkpoint), "--terrain", "linear_stairs", "--seconds", "0.5", "--num-robots", "2",
              "--out", str(rrd))
    assert res.returncode == 0, res.stderr[-3000:]
    assert rrd.stat().st_size > 10_000


def test_evaluate_writes_report(tiny_checkpoint: Path, tmp_path: Path) -> None:
    res = run("evaluate.py", str(tiny_checkpoint), str(tiny_checkpoint), "--names", "a", "b", "--sets", "locomotion",
              "--robots", "2", "--weights", "raw", "auto", "--physics", "nominal",            # weights per checkpoint
              "--out-dir", str(tmp_path))
    assert res.returncode == 0, res.stderr[-3000:]
    report = (tmp_path / "report.md").read_text()
    assert "| a |" in report and "| b |" in report and (tmp_path / "results.json").exists()
    assert "Weights: a: raw; b: raw." in report                       # the tiny run kept no moving average
    assert "nominal physics" in report and json.loads((tmp_path / "results.json").read_text())["physics"] == "nominal"
    res = run("evaluate.py", str(tiny_checkpoint), "--weights", "ema", "--out-dir", str(tmp_path / "no"))
    assert res.returncode != 0 and "holds no weight average" in res.stderr and not (tmp_path / "no").exists()


def test_evaluate_writes_both_physics_labelled(tiny_checkpoint: Path, tmp_path: Path) -> None:
    """The default --physics both: each physics alone in its folder (with the sweep's plot), and both labelled."""
    res = run("evaluate.py", str(tiny_checkpoint), "--sets", "stairs_10", "--robots", "2", "--out-dir", str(tmp_path))
    assert res.returncode == 0, res.stderr[-3000:]
    for ph in ("nominal", "randomized"):
        assert json.loads((tmp_path / ph / "results.json").read_text())["physics"] == ph
    top = json.loads((tmp_path / "results.json").read_text())
    assert sorted(top["physics"]) == ["nominal", "randomized"] and top["robots"] == 2
    report = (tmp_path / "report.md").read_text()
    assert "evaluation report: randomized physics" in report and "evaluation report: nominal physics" in report


def test_evaluate_runs_a_scenario_shared_by_two_sets_once(tiny_checkpoint: Path, tmp_path: Path) -> None:
    res = run("evaluate.py", str(tiny_checkpoint), "--sets", "stairs_10", "stairs_10_15", "--robots", "2",
              "--physics", "randomized", "--out-dir", str(tmp_path))
    assert res.returncode == 0, res.stderr[-3000:]
    assert "2/2" in res.stderr and "3/3" not in res.stderr          # the 10 cm flight is in both sets
    report = (tmp_path / "report.md").read_text()
    assert "## stairs_10\n" in report and "## stairs_10_15" in report


def test_evaluate_refuses_bad_weights_and_names(tiny_checkpoint: Path, tmp_path: Path) -> None:
    ck = str(tiny_checkpoint)
    res = run("evaluate.py", ck, ck, "--weights", "raw", "raw", "raw", "--out-dir", str(tmp_path / "a"))
    assert res.returncode != 0 and "one per checkpoint (2), got 3" in res.stderr
    res = run("evaluate.py", ck, ck, "--out-dir", str(tmp_path / "b"))       # the same file twice, no names
    assert res.returncode != 0 and "--names must be distinct" in res.stderr
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_average_writes_a_loadable_checkpoint(tiny_checkpoint: Path, tmp_path: Path) -> None:
    from dwqpp.training.checkpoint import load_policy_state

    out = tmp_path / "mean.pt"
    res = run("average.py", str(tiny_checkpoint), str(tiny_checkpoint), "--out", str(out))
    assert res.returncode == 0, res.stderr[-3000:]
    mean, _ = load_policy_state(out)
    raw, _ = load_policy_state(tiny_checkpoint)
    assert all(torch.equal(mean[k], raw[k]) for k in raw if torch.is_tensor(raw[k]))   # the mean of x and x is x
    res = run("average.py", str(tiny_checkpoint), str(out), "--out", str(out))
    assert res.returncode != 0 and "is one of the inputs" in res.stderr


def test_bad_input_is_refused_before_any_work(tmp_path: Path) -> None:
    res = run("dreamwaqpp.py", "--env.num-envs", "0", "--out-dir", str(tmp_path / "x"))
    assert res.returncode != 0 and "num_envs" in res.stderr
    res = run("play.py", str(tmp_path / "missing.pt"))
    assert res.returncode != 0 and "does not exist" in res.stderr


def test_stairs_preset_is_the_documented_command_line(monkeypatch: pytest.MonkeyPatch) -> None:
    """``--preset stairs`` and the stairs phase's flags in the released model card (checkpoints/dreamwaqpp/README.md)
    give one config."""
    monkeypatch.syspath_prepend(str(ROOT / "recipes"))
    import dreamwaqpp as recipe

    flags = ["--preset", "cpu",
             "--env.terrain.proportions", "0.0625", "0.125", "0.0625", "0.0625", "0.375", "0.1875", "0.0625", "0.0625",
             "--env.terrain.min-step-height", "0.02", "--env.commands.yaw-rate", "-0.25", "0.25",
             "--env.rewards.foot-clearance", "-10.0", "--env.rewards.foot-clearance-lookahead", "0.1",
             "--iterations", "3000"]
    assert recipe.parse(["--preset", "stairs"]) == recipe.parse(flags)
    assert recipe.parse(["--preset", "stairs"]) != recipe.parse(["--preset", "cpu"])


def test_evaluate_videos_writes_a_clip_per_scenario_linked_from_the_report(tiny_checkpoint: Path,
                                                                           tmp_path: Path) -> None:
    import imageio.v2 as imageio

    res = run("evaluate.py", str(tiny_checkpoint), "--names", "tiny", "--sets", "stairs_10", "--robots", "2",
              "--physics", "nominal", "--videos", "--video-robots", "2", "--out-dir", str(tmp_path))
    assert res.returncode == 0, res.stderr[-3000:]
    clip = tmp_path / "videos" / "tiny_stairs_rise0.10_run0.3.mp4"
    reader = imageio.get_reader(clip, format="FFMPEG")
    assert reader.count_frames() == 250 and tuple(reader.get_meta_data()["size"]) == (640, 240)   # 10 s, 2 robots
    assert "(videos/tiny_stairs_rise0.10_run0.3.mp4)" in (tmp_path / "report.md").read_text()
    res = run("evaluate.py", str(tiny_checkpoint), "--robots", "2", "--videos", "--video-robots", "3",
              "--out-dir", str(tmp_path / "no"))
    assert res.returncode != 0 and "--video-robots must be in [1, min(--robots, 8)], got 3" in res.stderr

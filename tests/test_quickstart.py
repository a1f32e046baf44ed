"""The README's quickstart, run as written: every command of its code block and the "Reuse a mechanism" snippet."""

from __future__ import annotations

import json
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


def section_blocks(heading: str, lang: str) -> list[str]:
    """The ``lang`` code blocks of the README section whose heading starts with ``heading``."""
    text = README.read_text()
    start = text.index(f"\n## {heading}")
    end = text.find("\n## ", start + 1)
    body = text[start:end if end >= 0 else None]
    return re.findall(rf"```{lang}\n(.*?)```", body, flags=re.S)


def quickstart_commands() -> list[list[str]]:
    (block,) = section_blocks("Quickstart", "bash")
    cmds = [shlex.split(line) for line in block.splitlines() if line.strip()]
    assert cmds and all(c[0] == "python" for c in cmds), "quickstart lines are python commands"
    return cmds


def test_readme_quickstart_commands_run_and_write_their_outputs() -> None:
    cmds = quickstart_commands()
    names = [Path(c[1]).name for c in cmds]
    assert names == ["evaluate.py", "play.py", "export.py"], names
    outs = []
    for cmd in cmds:
        done = subprocess.run([sys.executable, *cmd[1:]], cwd=ROOT, capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, f"{shlex.join(cmd)} failed:\n{done.stdout[-2000:]}\n{done.stderr[-4000:]}"
        outs.append(ROOT / cmd[cmd.index("--out-dir" if "--out-dir" in cmd else "--out") + 1])
    both = json.loads((outs[0] / "results.json").read_text())["physics"]
    assert set(both) == {"nominal", "randomized"}                          # every scenario under both, labelled
    for physics, results in both.items():
        assert results["physics"] == physics and set(results["checkpoints"]) == {"dreamwaqpp", "blind"}
        for scores in results["checkpoints"].values():
            assert {"stairs_rise0.10_run0.3", "stairs_rise0.15_run0.3"} <= set(scores)
    report = (outs[0] / "report.md").read_text()
    assert "nominal physics" in report and "randomized physics" in report
    assert outs[1].stat().st_size > 0                                             # the rerun recording
    video = ROOT / cmds[1][cmds[1].index("--video") + 1]
    assert video.stat().st_size > 0                                               # and the video
    assert {"policy.pt", "policy.onnx", "contract.json"} <= {p.name for p in outs[2].iterdir()}


def test_readme_reuse_snippet_runs_and_prints_what_it_says() -> None:
    (snippet,) = section_blocks("Reuse a mechanism", "python")
    done = subprocess.run([sys.executable, "-c", snippet], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-4000:]
    expected = re.search(r"= (\d+\.\d+)\s*$", snippet.strip()).group(1)       # the comment's hand-computed value
    assert float(done.stdout.split()[-1]) == pytest.approx(float(expected), abs=1e-3)


def test_readme_picture_exists_and_is_small() -> None:
    text = README.read_text()
    (gif,) = re.findall(r"!\[[^]]*\]\((docs/media/[^)]+\.gif)\)", text)
    assert (ROOT / gif).stat().st_size < 5_000_000
    assert f"--video {gif}" in text                                               # the command that made it

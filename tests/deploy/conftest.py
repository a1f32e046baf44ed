"""The released checkpoints exported once for the deployment tests."""

from __future__ import annotations

from pathlib import Path

import pytest

from dwqpp.training.checkpoint import read_policy
from dwqpp.training.export import export

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="package")
def exports(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Path, object]]:
    out = {}
    for name in ("dreamwaqpp", "dreamwaq_blind"):
        state, cfg, _ = read_policy(ROOT / "checkpoints" / name)
        out[name] = (export(cfg, state, tmp_path_factory.mktemp(name))["onnx"].parent, cfg)
    return out



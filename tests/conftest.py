"""Test-wide settings: one torch thread (MuJoCo's native threads and other processes share the 2 cores, and two
torch threads then collapse, docs/reference.md, "MuJoCo facts"), headless MuJoCo."""

from __future__ import annotations

import os

import torch

os.environ.setdefault("MUJOCO_GL", "egl")
torch.set_num_threads(1)

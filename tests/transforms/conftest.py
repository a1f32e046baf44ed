"""Puts the repository root on ``sys.path`` so plain ``pytest`` finds ``tests.contract`` and ``tests.toy_env``.

(``python -m pytest`` from the root does this already; ``pythonpath = ["."]`` in pyproject would replace this file.)
"""

from __future__ import annotations

import sys
from pathlib import Path

_ROOT = str(Path(__file__).resolve().parents[2])
if _ROOT not in sys.path:
    sys.path.insert(0, _ROOT)

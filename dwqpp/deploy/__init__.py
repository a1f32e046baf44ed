"""The robot-side runtime and its state, in numpy only (no torch, no TorchRL): what a deployed policy needs kept between
calls. ``state.py``: the proprioceptive observation from raw sensor values, its history (DreamWaQ++ Sec.
Proprioceptive Encoder) and the SE(3) exteroceptive memory (Eq. 2-3), each the same math as the training transform
it mirrors (``transforms/history.py``, ``transforms/memory.py``; ``tests/deploy/``). ``runtime.py``: the
``Runtime`` around an exported ``policy.onnx`` and its ``contract.json`` (onnxruntime, imported when one is built)."""

from dwqpp.deploy.runtime import Faults, Runtime
from dwqpp.deploy.state import ExteroceptiveMemoryNp, ProprioHistoryNp, proprio_observation, quat_to_matrix

__all__ = ["ExteroceptiveMemoryNp", "Faults", "ProprioHistoryNp", "Runtime", "proprio_observation",
           "quat_to_matrix"]

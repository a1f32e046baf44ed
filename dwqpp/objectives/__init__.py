"""Losses and training schedules of DreamWaQ++ (Eq. 1, 6-15): pure-torch cores with TorchRL ``LossModule`` wrappers."""

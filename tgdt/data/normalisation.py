"""State normalisation and action targets, shared by training (the data modules) and acting (the policy).

Kept free of heavy imports: :mod:`tgdt.policy` reads it at every step.
"""

from __future__ import annotations

import numpy as np

# State normalisation, the same in training and at test time (tgdt.policy):
# std is floored at STD_FLOOR x the mean std over dimensions, so a dimension that is (nearly)
# constant in the training data (Meta-World's unused object slots) is not blown up by 1e6 on a
# test task; normalised states are clipped to +-STATE_CLIP.
STD_FLOOR = 1e-2
STATE_CLIP = 10.0
# Action targets are shrunk into +-ACTION_LIMIT: the decoder's head is a tanh, and a target of
# exactly +-1 (Meta-World's clipped actions) pulls its pre-activation to infinity.
ACTION_LIMIT = 0.999


def state_statistics(observations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and floored std per dimension of (N, obs) training observations."""
    mean, std = observations.mean(0), observations.std(0)
    floor = max(STD_FLOOR * float(std.mean()), 1e-6)
    return mean.astype(np.float32), np.maximum(std, floor).astype(np.float32)


def normalise_states(states, mean, std):
    """``(states - mean) / std`` clipped to +-STATE_CLIP; numpy arrays or torch tensors."""
    x = (states - mean) / std
    return x.clip(-STATE_CLIP, STATE_CLIP)

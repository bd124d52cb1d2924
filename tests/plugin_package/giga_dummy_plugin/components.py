"""The dummy plugin's components."""

import numpy as np

from giga.errors import ComponentUnavailable
from giga.geometry import make_pose, so3_exp
from giga.interfaces import DepthModel, Tracker
from giga.types import TrackResult


class NoisyGroundTruthTracker(Tracker):
    """Ground-truth poses perturbed by seeded noise; every ``every``-th frame is a keyframe."""

    requires = frozenset({"gt_poses"})

    def __init__(self, sigma_m: float = 0.01, sigma_deg: float = 0.1, every: int = 5, seed: int = 0):
        self.sigma_m, self.sigma_rad, self.every = sigma_m, np.radians(sigma_deg), every
        self.rng = np.random.default_rng(seed)

    def track(self, frame, depth, context):
        noise = make_pose(so3_exp(self.rng.normal(0, self.sigma_rad, 3)), self.rng.normal(0, self.sigma_m, 3))
        return TrackResult(pose=frame.gt_pose @ noise, is_keyframe=frame.index % self.every == 0)


class NeedsCudaDepth(DepthModel):
    """Always unavailable here: falls back to the dataset's depth, else to none."""

    def __init__(self):
        raise ComponentUnavailable("this depth model needs CUDA, and there is none", fallback=("gt", "none"))

    def predict(self, frame):  # never reached
        raise AssertionError

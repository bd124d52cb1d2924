"""giga: large-scale monocular SLAM with hierarchical Gaussian splats (GigaSLAM, ICCV 2025).

Importing ``giga`` is cheap on purpose: no torch, no OpenCV. Heavy modules are imported by the
components that need them.
"""

__version__ = "0.1.0"

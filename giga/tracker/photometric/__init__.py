"""Tracker ``photometric``: MonoGS-style pose optimisation against the rendered map."""

from giga.tracker.photometric.tracker import PhotometricTracker

__all__ = ["PhotometricTracker"]

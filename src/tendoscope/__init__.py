"""tendoscope: shape and velocity estimation of tendon-driven soft manipulators."""

__version__ = "0.1.0"

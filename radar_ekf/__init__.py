"""radar-ekf: tracking a manoeuvring target from a moving observer with 3-D radar
measurements, filterpy's Extended Kalman Filter and a chi-square manoeuvre detector
(after Jahan et al.; the model as corrected in MODEL.md)."""

from __future__ import annotations

__version__ = "0.1.0"

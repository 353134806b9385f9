"""armik: human-like (Wang 1999) inverse kinematics and a teleoperation bridge for robot arms."""

from __future__ import annotations

__version__ = "0.1.0"

"""Servo layer: Dynamixel bus, joint-to-tick mapping with clamping, and a Protocol 2.0 simulator.

This package knows nothing of hands or inverse kinematics and never imports `armik`.
"""

from __future__ import annotations

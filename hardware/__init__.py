"""Servo layer: Dynamixel bus, joint-to-tick mapping with clamping, a Protocol 1.0/2.0 simulator.

This package knows nothing of hands or inverse kinematics and never imports `armik`.
"""

from __future__ import annotations

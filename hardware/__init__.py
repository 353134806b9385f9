"""Servo layer: Dynamixel bus, joint-to-tick mapping with clamping, a Protocol 1.0/2.0 simulator.

This package knows nothing of hands or inverse kinematics and never imports `armik`.

The names of `__all__` are its front door (docs/hardware.md, "From Python"), imported on first
use (PEP 562) so that importing one module of the package does not load them all.
"""

from __future__ import annotations

import importlib
from typing import Any

#: Public name -> the module that defines it.
_HOMES = {
    "DynamixelBus": "armik_hardware.bus",
    "PresentState": "armik_hardware.servo_bus",
    "Rig": "armik_hardware.rig",
    "ServoSpec": "armik_hardware.rig",
    "BusSpec": "armik_hardware.rig",
    "TorquePolicy": "armik_hardware.rig",
    "JOINT_NAMES": "armik_hardware.rig",
    "load_rig": "armik_hardware.rig_toml",
    "load_bus_rigs": "armik_hardware.rig_toml",
    "BusError": "armik_hardware.errors",
    "CommError": "armik_hardware.errors",
    "PortOpenError": "armik_hardware.errors",
    "RigError": "armik_hardware.errors",
    "ServoFault": "armik_hardware.errors",
    "ServoNotResponding": "armik_hardware.errors",
    "ServoHardwareError": "armik_hardware.errors",
    "ServoWatchdogTripped": "armik_hardware.errors",
    "ServoTorqueLost": "armik_hardware.errors",
    "PortLost": "armik_hardware.errors",
    "make_chain": "armik_hardware.sim",
    "chain_from_rig": "armik_hardware.sim.rig_chain",
    "sim_port_handler": "armik_hardware.sim.mock_serial",
    "PtyServer": "armik_hardware.sim.pty_server",
    "SimulatorProcess": "armik_hardware.sim.process",
}

__all__ = list(_HOMES)


def __getattr__(name: str) -> Any:
    """A name of `__all__`, imported from its module the first time it is read."""
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module 'armik_hardware' has no attribute {name!r}")
    value = getattr(importlib.import_module(home), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})

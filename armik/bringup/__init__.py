"""Rig bring-up: the read-only pre-flight (`armik check`) and the guided calibration.

Both talk to the servos through `armik_hardware.probe` (Ping and Read only): neither configures the
chain nor switches torque.
"""

from armik.bringup.calibrate import CalibrationResult as CalibrationResult
from armik.bringup.calibrate import CalibrationStep as CalibrationStep
from armik.bringup.calibrate import JointCalibration as JointCalibration
from armik.bringup.calibrate import run_calibration as run_calibration
from armik.bringup.check import CheckReport as CheckReport
from armik.bringup.check import run_check as run_check
from armik.bringup.command import add_calibrate_command as add_calibrate_command
from armik.bringup.command import add_check_command as add_check_command
from armik.bringup.findings import Finding as Finding

__all__ = [
    "CalibrationResult",
    "CalibrationStep",
    "JointCalibration",
    "run_calibration",
    "CheckReport",
    "run_check",
    "add_check_command",
    "add_calibrate_command",
    "Finding",
]

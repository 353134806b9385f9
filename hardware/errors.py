"""Exceptions raised by the servo layer.

Each message names the servo (ID and joint where known), what happened and what to do next; the
values stay on the exception as attributes.
"""

from __future__ import annotations

try:
    from termios import error as _termios_error

    #: What a serial device that fails raises beneath dynamixel-sdk: OSError (pyserial's
    #: SerialException is one) and, from ``tcflush`` in ``clearPort``, ``termios.error``.
    DEVICE_ERRORS: tuple[type[Exception], ...] = (OSError, _termios_error)
except ImportError:  # Windows: no termios
    DEVICE_ERRORS = (OSError,)


class BusError(Exception):
    """Base of every error the servo layer raises on purpose."""


class UnknownModelError(BusError):
    """A servo model is not in the control tables that dynamixel-sdk ships."""


class UnsupportedModelError(UnknownModelError):
    """A servo model is known but armik cannot drive it (e.g. other position/velocity units)."""


class SetupError(BusError):
    """A servo cannot be set up (it holds torque, or refuses a write)."""


class BackupError(BusError):
    """An EEPROM backup could not be stored, so the EEPROM write it guards does not happen."""


class RestoreError(BusError):
    """A backup cannot be put back (unreadable file, another model, a servo holding torque)."""


class BackupMismatchError(RestoreError):
    """The backup is of another model than the servo at that ID: the input is wrong, not the bus."""


class PortOpenError(BusError):
    """The serial port could not be opened (missing, busy, or no permission)."""


class CommError(BusError):
    """A transaction failed at the protocol level (timeout, CRC, no status packet).

    Attributes:
        servo_id: The servo addressed, or None (a broadcast, a sync write, several servos).
        result_code: dynamixel-sdk's result code of the last try (``COMM_RX_TIMEOUT`` = -3001,
            ``COMM_RX_CORRUPT`` = -3002, ...), or None where no single transaction failed.
        result_text: The SDK's words for it ("There is no status packet!"), or "".
    """

    def __init__(
        self,
        message: str,
        *,
        servo_id: int | None = None,
        result_code: int | None = None,
        result_text: str = "",
    ) -> None:
        super().__init__(message)
        self.servo_id = servo_id
        self.result_code = result_code
        self.result_text = result_text


class ServoFault(BusError):  # noqa: N818 -- a fault the servo reports, not a program error
    """A servo reported a hardware error or stopped answering.

    Attributes:
        servo_ids: The servos at fault (empty when the whole bus is: `PortLost`). The bus keeps
            them out of its exit path, so that the healthy joints can still be held or lowered.
    """

    servo_ids: tuple[int, ...] = ()


class RigError(BusError):
    """The servo side of a rig file is invalid (missing key, bad value, out-of-range limit).

    Attributes:
        path: The rig file, or ``"<rig>"`` when the rig was built in code.
        key: The dotted key that is wrong (e.g. ``"servo.elbow_flexion.max_rad"``); ``""``
            when the file as a whole is (unreadable, not TOML).
        problem: What is wrong with it, including the valid range.
    """

    def __init__(self, path: str, key: str, problem: str) -> None:
        self.path = path
        self.key = key
        self.problem = problem
        super().__init__(f"{path}: {key}: {problem}" if key else f"{path}: {problem}")

    def __reduce__(self) -> tuple[type, tuple[object, ...]]:
        return (type(self), (self.path, self.key, self.problem))  # pickles


class ServoMismatchError(BusError):
    """Servos on the bus do not match the rig: missing IDs, wrong models, or failed read-back.

    Attributes:
        summary: What is wrong, in one phrase (``"servos do not match the rig"``).
        problems: One line per servo, e.g. ``"ID 4 (elbow_flexion): no reply to ping"``.
    """

    def __init__(self, summary: str, problems: list[str]) -> None:
        self.summary = summary
        self.problems = list(problems)
        super().__init__(f"{summary}: " + "; ".join(self.problems))

    def __reduce__(self) -> tuple[type, tuple[object, ...]]:
        return (type(self), (self.summary, self.problems))  # pickles


class ServoNotResponding(ServoFault):
    """A servo stopped answering for longer than the rig's fault budget.

    Only the first silent servo of the read is named, and kept out of the exit path: in a Sync
    Read every servo listed after a silent one stays silent too (the chain stalls), so the others
    may well be healthy. The exit path asks each of them on its own, and names any that still
    does not answer (`armik_hardware.torque_policy`).

    Attributes:
        servo_id: The servo's bus ID.
        joint: The joint it drives.
        silent_s: How long it has been silent, seconds.
        result: The last SDK result text (e.g. "There is no status packet").
    """

    def __init__(self, servo_id: int, joint: str, silent_s: float, result: str) -> None:
        self.servo_id = servo_id
        self.servo_ids = (servo_id,)
        self.joint = joint
        self.silent_s = silent_s
        self.result = result
        super().__init__(
            f"servo ID {servo_id} ({joint}) not answering for {silent_s * 1e3:.0f} ms ({result}); "
            "check its cable and power, then `armik scan` the port"
        )

    def __reduce__(self) -> tuple[type, tuple[object, ...]]:
        return (type(self), (self.servo_id, self.joint, self.silent_s, self.result))  # pickles


def after_hardware_error(holding: bool | None) -> str:
    """What a servo with a latched hardware error does, and what to do, for a message.

    A servo shuts its torque off only for the errors its Shutdown register lists (the factory
    mask leaves out the input-voltage error): one that still holds must be supported before it
    is power-cycled or rebooted, or the arm drops.
    """
    if holding:
        return (
            "the servo still holds (its Shutdown register leaves this error out): support the "
            "arm, fix the cause, then reboot the servo (power cycle or reboot)"
        )
    return (
        "the servo has shut its torque off; fix the cause, then reboot it (power cycle or reboot)"
    )


class ServoHardwareError(ServoFault):
    """A servo raised its alert bit; its Hardware_Error_Status register is decoded to words.

    Attributes:
        servo_id: The servo's bus ID.
        joint: The joint it drives.
        status: Raw Hardware_Error_Status value (register 70).
        words: The set bits as words (e.g. ``("overload",)``).
        holding: Its Torque_Enable read 1 after the error (None: not read): the error is not in
            its Shutdown mask, and the joint still carries the arm.
    """

    def __init__(
        self,
        servo_id: int,
        joint: str,
        status: int,
        words: tuple[str, ...],
        holding: bool | None = None,
    ) -> None:
        self.servo_id = servo_id
        self.servo_ids = (servo_id,)
        self.joint = joint
        self.status = status
        self.words = words
        self.holding = holding
        what = ", ".join(words) if words else "unknown alert"
        super().__init__(
            f"servo ID {servo_id} ({joint}) hardware error 0x{status:02X}: {what}; "
            + after_hardware_error(holding)
        )

    def __reduce__(self) -> tuple[type, tuple[object, ...]]:
        args = (self.servo_id, self.joint, self.status, self.words, self.holding)
        return (type(self), args)  # pickles


class ServoWatchdogTripped(ServoFault):
    """The host fell silent for longer than the Bus_Watchdog: the servos stopped and ignore goals.

    Attributes:
        servo_ids: The tripped servos.
        joints: Their joints.
        gap_s: How long the host had not written, seconds.
    """

    def __init__(self, servo_ids: list[int], joints: list[str], gap_s: float) -> None:
        self.servo_ids = tuple(servo_ids)
        self.joints = list(joints)
        self.gap_s = gap_s
        who = ", ".join(f"ID {i} ({j})" for i, j in zip(servo_ids, joints, strict=True))
        super().__init__(
            f"bus watchdog tripped on {who} after {gap_s * 1e3:.0f} ms without goals (the host "
            "stalled): the servos stopped and hold there, refusing goals until the watchdog is "
            "cleared; the exit path clears it before the torque policy, and torque_on() clears it "
            "to resume"
        )

    def __reduce__(self) -> tuple[type, tuple[object, ...]]:
        return (type(self), (self.servo_ids, self.joints, self.gap_s))  # pickles


class ServoTorqueLost(ServoFault):  # noqa: N818 -- a fault, named like the other ServoFaults
    """A servo that should hold reads Torque_Enable = 0: it rebooted or browned out.

    Its RAM is back at power-up values (torque off, no watchdog, no profile), so the joint went
    limp; it is left alone until someone looks at it.

    Attributes:
        servo_id: The servo's bus ID.
        joint: The joint it drives.
    """

    def __init__(self, servo_id: int, joint: str) -> None:
        self.servo_id = servo_id
        self.servo_ids = (servo_id,)
        self.joint = joint
        super().__init__(
            f"servo ID {servo_id} ({joint}) lost torque (it rebooted or its supply browned out): "
            "the joint is limp; check its power and cable, then start again"
        )

    def __reduce__(self) -> tuple[type, tuple[object, ...]]:
        return (type(self), (self.servo_id, self.joint))  # pickles


def left_limp(fault: ServoFault) -> bool:
    """True when a fault is known to have taken the servo's torque off.

    A rebooted servo (`ServoTorqueLost`) and one that shut down on a hardware error have no
    torque; a silent one, or one whose error its Shutdown register leaves out (or whose
    Torque_Enable was not read), may still hold its joint where it is.
    """
    if isinstance(fault, ServoTorqueLost):
        return True
    return isinstance(fault, ServoHardwareError) and fault.holding is False


class PortLost(ServoFault):  # noqa: N818 -- a fault, named like the other ServoFaults
    """The serial port itself failed mid-session: every servo is out of reach.

    Attributes:
        port: The device path.
        reason: The operating system's words (e.g. "Input/output error").
    """

    def __init__(self, port: str, reason: str) -> None:
        self.port = port
        self.reason = reason
        super().__init__(
            f"the port {port} failed ({reason}): check that the USB adapter is still plugged in "
            "and powered, then `armik scan` it"
        )

    def __reduce__(self) -> tuple[type, tuple[object, ...]]:
        return (type(self), (self.port, self.reason))  # pickles

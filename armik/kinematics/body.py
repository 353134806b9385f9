"""Segment lengths of the arm model (Wang 1999 §2: upper arm, forearm, hand links)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from armik.errors import ConfigError

# Segment length / stature ratios of Drillis & Contini (1966), as tabulated in D. A. Winter,
# "Biomechanics and Motor Control of Human Movement", 4th ed. (Wiley 2009), Fig. 4.1:
# upper arm (shoulder–elbow) 0.186 H, forearm (elbow–wrist) 0.146 H, hand (wrist–fingertip) 0.108 H.
UPPER_ARM_PER_STATURE = 0.186
FOREARM_PER_STATURE = 0.146
HAND_PER_STATURE = 0.108
# The grip centre of a power grasp sits about mid-palm, ≈ 0.43 of the wrist–fingertip length
# (approximation, chosen so the default body's 0.08 m hand matches a 1.75 m stature).
GRIP_CENTRE_PER_HAND = 0.43


@dataclass(frozen=True, slots=True)
class ArmBody:
    """Link lengths of one arm, metres.

    Attributes:
        upper_arm_m: Shoulder centre S to elbow centre E.
        forearm_m: Elbow centre E to wrist centre W.
        hand_m: Wrist centre W to the grip centre (drawing and grip offsets only; the IK target
            is the wrist centre).
    """

    upper_arm_m: float = 0.30
    forearm_m: float = 0.27
    hand_m: float = 0.08

    def __post_init__(self) -> None:
        for name in ("upper_arm_m", "forearm_m", "hand_m"):
            value = getattr(self, name)
            plausible = isinstance(value, (int, float)) and math.isfinite(value)
            link = name != "hand_m"  # the arm's two links are at least a centimetre long
            if not (plausible and (value >= 0.01 if link else value > 0.0) and value <= 5.0):
                raise ConfigError(
                    f"body {name} = {value!r}: must be a length in metres, "
                    f"{'at least 1 cm' if link else 'above 0'} and at most 5 m",
                    key=name,
                )

    @classmethod
    def from_stature(cls, stature_m: float) -> ArmBody:
        """Scale the links from a person's stature with Drillis & Contini's ratios.

        Raises:
            ConfigError: The stature is not a plausible adult height (0.5–2.5 m).
        """
        if not (math.isfinite(stature_m) and 0.5 <= stature_m <= 2.5):
            raise ConfigError(
                f"stature {stature_m!r} m outside the plausible range [0.5, 2.5] m", key="stature_m"
            )
        return cls(
            upper_arm_m=UPPER_ARM_PER_STATURE * stature_m,
            forearm_m=FOREARM_PER_STATURE * stature_m,
            hand_m=GRIP_CENTRE_PER_HAND * HAND_PER_STATURE * stature_m,
        )

    @property
    def reach_m(self) -> float:
        """Largest shoulder–wrist distance (arm straight)."""
        return self.upper_arm_m + self.forearm_m

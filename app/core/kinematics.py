"""Vehicle kinematics (planning model §2): arc times, rotation, the clearance rule.

A vehicle is *moving* (at cruise speed v) or *stopped* at every node. An arc's time depends
on its length and on the state at both ends: trapezoidal when there is room to reach v,
triangular between two stops on a short arc, and impossible in the few cases §2 names.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from app.core.conflicts import TIME_EPS
from app.core.errors import InvalidProfile

__all__ = ["LENGTH_EPS", "STRAIGHT_DEGREES", "VehicleProfile", "turn_angle"]

#: Lengths (m) this close count as equal: float noise of coordinates and sums.
LENGTH_EPS = 1e-9
#: A change of heading under this many degrees counts as straight on (§1).
STRAIGHT_DEGREES = 1.0


def turn_angle(heading_from: float, heading_to: float) -> float:
    """Rotation in degrees (0 … 180) from one heading to another; under 1° is 0."""
    diff = abs(heading_to - heading_from) % 360.0
    angle = min(diff, 360.0 - diff)
    return 0.0 if angle < STRAIGHT_DEGREES else angle


@dataclass(frozen=True, slots=True)
class VehicleProfile:
    """Speed v (m/s), acceleration a and deceleration d (m/s², None = instantaneous),
    rotation time per 90° (s, 0 = free) and clearance (s)."""

    speed: float = 1.0
    acceleration: float | None = 2.0
    deceleration: float | None = 2.0
    rotation_time: float = 1.0
    clearance: float = 0.5

    def __post_init__(self) -> None:
        if not (math.isfinite(self.speed) and self.speed > 0):
            raise InvalidProfile(f"speed must be a positive number of m/s, got {self.speed}")
        for name in ("acceleration", "deceleration"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value > 0):
                raise InvalidProfile(
                    f"{name} must be positive (m/s²) or null for instantaneous, got {value}"
                )
        if not (math.isfinite(self.rotation_time) and self.rotation_time >= 0):
            raise InvalidProfile(
                f"rotation_time must be ≥ 0 s per 90°, got {self.rotation_time}"
            )
        if not (math.isfinite(self.clearance) and self.clearance > 0):
            raise InvalidProfile(f"clearance must be > 0 s, got {self.clearance}")
        needed = self.min_clearance
        if self.clearance < needed - TIME_EPS:
            raise InvalidProfile(
                f"clearance {self.clearance} s is too small for speed {self.speed} m/s and "
                f"acceleration {self.acceleration} m/s²: a follower could close in on a "
                f"leader pulling away from a stop; use clearance ≥ {needed:.6g} s (v/(2a))"
            )

    # -- derived quantities -------------------------------------------------------------
    @property
    def min_clearance(self) -> float:
        """The smallest clearance §2 allows: v/(2a), or just above 0 if a is instantaneous."""
        return 0.0 if self.acceleration is None else self.speed / (2 * self.acceleration)

    @property
    def accel_time_extra(self) -> float:
        """Time lost to accelerating from a stop, v/(2a)."""
        return 0.0 if self.acceleration is None else self.speed / (2 * self.acceleration)

    @property
    def decel_time_extra(self) -> float:
        """Time lost to braking to a stop, v/(2d)."""
        return 0.0 if self.deceleration is None else self.speed / (2 * self.deceleration)

    @property
    def accel_distance(self) -> float:
        """L_a = v²/2a, the distance to reach cruise speed from a stop."""
        a = self.acceleration
        return 0.0 if a is None else self.speed**2 / (2 * a)

    @property
    def decel_distance(self) -> float:
        """L_d = v²/2d, the distance to stop from cruise speed."""
        d = self.deceleration
        return 0.0 if d is None else self.speed**2 / (2 * d)

    def rotation(self, angle_degrees: float) -> float:
        """Time to rotate by an angle while stopped: t_r · θ / 90°."""
        return self.rotation_time * angle_degrees / 90.0

    def arc_time(self, length: float, start_stopped: bool, end_stopped: bool) -> float | None:
        """Time to run an arc of `length` between the given states, or None if impossible.

        Impossible: leaving at cruise speed an arc too short to reach v from a stop, or
        stopping at the end of an arc entered at speed that is shorter than L_d.
        """
        v = self.speed
        if start_stopped and end_stopped:
            if length + LENGTH_EPS >= self.accel_distance + self.decel_distance:
                return length / v + self.accel_time_extra + self.decel_time_extra
            return self._triangular_time(length)
        if start_stopped:
            if length + LENGTH_EPS < self.accel_distance:
                return None
            return length / v + self.accel_time_extra
        if end_stopped:
            if length + LENGTH_EPS < self.decel_distance:
                return None
            return length / v + self.decel_time_extra
        return length / v

    def _triangular_time(self, length: float) -> float:
        # Peak speed v_p = sqrt(2·L·a·d/(a+d)); with one side instantaneous the limit is
        # sqrt(2·L·x) for the finite side x.  Both instantaneous never gets here (L_a+L_d=0).
        a, d = self.acceleration, self.deceleration
        if a is None:
            assert d is not None
            return math.sqrt(2 * length * d) / d
        if d is None:
            return math.sqrt(2 * length * a) / a
        peak = math.sqrt(2 * length * a * d / (a + d))
        return peak / a + peak / d

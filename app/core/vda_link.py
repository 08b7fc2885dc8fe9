"""What the service knows of an AGV's VDA 5050 vehicle: its binding (manufacturer and
serial number, which name its MQTT topics), its last `connection` state and the last
order rejection it reported. The bridge (app/vda5050/) writes the last two; the service
only keeps and shows them, so an operator sees a vehicle that went away or refused an
order on the AGV resource itself."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["CONNECTION_STATES", "VdaLink"]

#: VDA 5050 2.0 `connection.connectionState` values.
CONNECTION_STATES = ("ONLINE", "OFFLINE", "CONNECTIONBROKEN")


@dataclass(frozen=True, slots=True)
class VdaLink:
    manufacturer: str
    serial_number: str
    #: The vehicle's last `connection` state (None: none seen yet).
    connection: str | None = None
    #: The last order rejection the vehicle reported (None: none since it was bound).
    last_error: str | None = None

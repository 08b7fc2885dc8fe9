"""A floor of real parts for the VDA 5050 tests and the benchmark: mosquitto, a real
`agv-planner serve` with a confirmed grid map, virtual AGVs of vda-5050-lib bound to AGVs
there, and the bridge between them. `Floor.errand` asks for a route the way a warehouse
system would; `Floor.wait_done` waits until the service has the goal reported and the
vehicle shows the order finished."""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field
from typing import Any

from app.client import AgvClient
from tests.support.serving import ServiceProcess, free_port
from tests.vda5050.harness import BridgeProcess, Broker, Observer, VirtualAgvs

__all__ = ["MAKER", "Floor", "grid_spec"]

MAKER = "acme"
SPEED = 2.0  # m/s, the map's and the vehicles' mean
CLEARANCE = 0.25  # s


def grid_spec(map_id: str, rows: int, cols: int, blocked: list[int]) -> dict[str, Any]:
    """A confirmed grid for vehicles that accelerate instantly: their speed, no rotation
    time (the virtual AGV turns at once), `length` given (its footprint along a lane, less
    than the spacing: a report at the next node proves it left the last)."""
    return {"id": map_id, "grid": {"rows": rows, "cols": cols, "spacing": 1.0,
                                   "blocked_nodes": blocked},
            "execution": "confirmed",
            "vehicle": {"speed": SPEED, "acceleration": None, "deceleration": None,
                        "rotation_time": 0.0, "clearance": CLEARANCE, "length": 0.9}}


@dataclass
class Floor:
    spec: dict[str, Any]
    starts: dict[str, int]  # agv id -> node
    spread: float = 0.3
    #: AGVs whose virtual vehicle runs in a process of its own (a test may kill it alone).
    solo: tuple[str, ...] = ()
    solo_agvs: dict[str, VirtualAgvs] = field(default_factory=dict)
    #: AGVs put on the map but not bound yet (a test binds them while the bridge runs).
    unbound: tuple[str, ...] = ()
    #: Give the bridge an unreachable base URL before the service's (`--api A,B`).
    dead_url_first: bool = False
    broker: Broker = field(init=False)
    service: ServiceProcess = field(init=False)
    api: AgvClient = field(init=False)
    agvs: VirtualAgvs = field(init=False)
    bridge: BridgeProcess = field(init=False)
    observer: Observer = field(init=False)
    nodes: dict[int, tuple[float, float]] = field(init=False)
    #: Every route as the service had it once its goal was reported (for the checker).
    finished: list[dict[str, Any]] = field(default_factory=list)

    @property
    def map_id(self) -> str:
        return str(self.spec["id"])

    def start(self) -> None:
        self.broker = Broker()
        self.broker.start()
        port = free_port()
        self.service = ServiceProcess(
            [str(_exe("agv-planner")), "serve", "--port", str(port), "--no-demo-map",
             "--log-level", "warning"], env={"AGV_STATE_PATH": ""}, port=port)
        url = self.service.wait()
        self.api = AgvClient(url)
        self.api.create_map(self.spec)
        geometry = self.api.get_map(self.map_id, geometry=True)
        assert geometry.nodes is not None
        self.nodes = {int(n.id): (n.x, n.y) for n in geometry.nodes}
        vehicles = []
        for agv, node in self.starts.items():
            self.api.set_agv_idle(self.map_id, agv, node)
            if agv not in self.unbound:
                self.bind(agv)
            x, y = self.nodes[node]
            vehicles.append({"manufacturer": MAKER, "serialNumber": agv, "mapId": self.map_id,
                             "x": x, "y": y, "theta": 0.0, "lastNodeId": str(node),
                             "speed": SPEED, "spread": self.spread})
        self.observer = Observer(self.broker)
        for vehicle in vehicles:
            if vehicle["serialNumber"] in self.solo:
                own = VirtualAgvs(self.broker, [vehicle])
                own.start()
                self.solo_agvs[vehicle["serialNumber"]] = own
        self.agvs = VirtualAgvs(self.broker, [v for v in vehicles
                                              if v["serialNumber"] not in self.solo])
        self.agvs.start()
        api = f"http://127.0.0.1:{free_port()},{url}" if self.dead_url_first else url
        self.bridge = BridgeProcess(api, self.broker)
        self.bridge.start()

    def bind(self, agv: str) -> None:
        self.api.update_agv(self.map_id, agv,
                            vda5050={"manufacturer": MAKER, "serial_number": agv})

    def stop(self) -> None:
        for own in self.solo_agvs.values():
            own.close()
        for part in ("bridge", "agvs", "observer", "broker"):
            thing = getattr(self, part, None)
            if thing is not None:
                thing.close()
        if hasattr(self, "api"):
            self.api.close()
        if hasattr(self, "service"):
            self.service.stop()

    def logs(self) -> str:
        return "\n".join(f"--- {name} ---\n{getattr(self, name).output()[-6000:]}"
                         for name in ("bridge", "agvs") if hasattr(self, name))

    # -- errands -----------------------------------------------------------------------------
    def errand(self, agv: str, goal: int) -> dict[str, Any]:
        """A route to `goal` from where the AGV stands, starting now (Unix seconds)."""
        route = self.api.plan_route(self.map_id, agv, None, goal, start_time=time.time())
        return route.model_dump(mode="json")

    def done(self, agv: str) -> bool:
        """The service has the goal reported and the vehicle shows its order finished."""
        route = self.api.get_route(self.map_id, agv).model_dump(mode="json")
        if route["reported"] < len(route["steps"]) - 1:
            return False
        state = self.observer.last_state(agv)
        return bool(state) and not state.get("nodeStates") and not state.get("edgeStates") \
            and not state.get("driving") and state.get("lastNodeId") == str(route["goal"])

    def wait_done(self, agvs: list[str], timeout: float) -> None:
        deadline = time.monotonic() + timeout
        pending = set(agvs)
        while pending and time.monotonic() < deadline:
            for agv in sorted(pending):
                if self.done(agv):
                    self.finished.append(self.api.get_route(self.map_id, agv)
                                         .model_dump(mode="json"))
                    pending.discard(agv)
            time.sleep(0.1)
        assert not pending, f"not finished within {timeout} s: {sorted(pending)}\n" \
            f"{self.logs()}"

    def checker_profile(self) -> dict[str, Any]:
        vehicle = self.spec["vehicle"]
        return {"v": vehicle["speed"], "a": None, "d": None, "t_r": 0.0,
                "c": vehicle["clearance"]}

    def checker_routes(self) -> list[dict[str, Any]]:
        """The finished routes in the checker's format; an AGV's first one stood at its
        start all along before it (it was put idle there)."""
        out = []
        seen: set[str] = set()
        for route in sorted(self.finished, key=lambda r: float(r["start_time"])):
            steps = [{"node": s["node"], "atime": s["atime"], "dtime": s["dtime"],
                      "tNode": s["tNode"], "heading_in": None, "heading_out": None}
                     for s in route["steps"]]
            item = {"agv_id": route["agv_id"], "start_time": route["start_time"],
                    "steps": steps}
            if route["agv_id"] not in seen:
                item["held_from"] = -math.inf
                seen.add(route["agv_id"])
            out.append(item)
        return out


def _exe(name: str) -> str:
    from pathlib import Path

    return str(Path(sys.executable).with_name(name))

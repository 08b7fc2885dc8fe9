"""pydantic v2 request (`XCreate`) and response (`XPublic`) schemas of the v1 API.

The core never sees these: the routers convert at the edge.
"""

from app.schemas.agvs import (
    AgvCreate,
    AgvList,
    AgvPublic,
    AgvUpdate,
    ClockCreate,
    ClockPublic,
    DelayCreate,
    ProgressCreate,
    ProgressPublic,
    Vda5050Binding,
)
from app.schemas.batches import BatchStatsPublic, RouteBatchCreate, RouteBatchPublic
from app.schemas.closures import ClosureCreate, ClosureList, ClosurePublic
from app.schemas.events import AgvRemovedData, ResetData
from app.schemas.health import HealthPublic, ProblemTypePublic, ReadyPublic
from app.schemas.maps import (
    ArcCreate,
    ArcPublic,
    GridCreate,
    MapCreate,
    MapList,
    MapPublic,
    MovingAICreate,
    NodeCreate,
    NodePublic,
    VehicleCreate,
    VehiclePublic,
)
from app.schemas.orders import (
    NodePositionPublic,
    OrderEdgePublic,
    OrderNodePublic,
    OrderPublic,
)
from app.schemas.problems import FieldError, Problem, ValidationProblem
from app.schemas.reservations import ReservationCreate, ReservationList, ReservationPublic
from app.schemas.routes import (
    BlockedPublic,
    PlanStatsPublic,
    RouteCommitted,
    RouteCreate,
    RouteList,
    RoutePublic,
    StepPublic,
    WaitPublic,
)

__all__ = [
    "AgvCreate",
    "AgvList",
    "AgvPublic",
    "AgvRemovedData",
    "AgvUpdate",
    "ArcCreate",
    "ArcPublic",
    "BatchStatsPublic",
    "BlockedPublic",
    "ClockCreate",
    "ClockPublic",
    "ClosureCreate",
    "ClosureList",
    "ClosurePublic",
    "DelayCreate",
    "FieldError",
    "GridCreate",
    "HealthPublic",
    "MapCreate",
    "MapList",
    "MapPublic",
    "MovingAICreate",
    "NodeCreate",
    "NodePositionPublic",
    "NodePublic",
    "OrderEdgePublic",
    "OrderNodePublic",
    "OrderPublic",
    "PlanStatsPublic",
    "Problem",
    "ProblemTypePublic",
    "ProgressCreate",
    "ProgressPublic",
    "ReadyPublic",
    "ReservationCreate",
    "ReservationList",
    "ReservationPublic",
    "ResetData",
    "RouteBatchCreate",
    "RouteBatchPublic",
    "RouteCommitted",
    "RouteCreate",
    "RouteList",
    "RoutePublic",
    "StepPublic",
    "ValidationProblem",
    "Vda5050Binding",
    "VehicleCreate",
    "VehiclePublic",
    "WaitPublic",
]

"""Running a plan on the arm through the Dynamixel SDK: checks, the cycle loop, faults, logs."""

from .budget import USB_LATENCY_S, CycleBudget
from .errors import (
    ArmRefused,
    CommunicationError,
    ExecutionError,
    ExecutionFault,
    HardwareError,
    PlanRefused,
    PortError,
)
from .executor import Executor
from .port import open_port
from .run_log import RunLog, free_log_path, load_run_log
from .servo_bus import BusState, ServoBus
from .settings import ExecutorSettings
from .summary import RunSummary

__all__ = [
    "ArmRefused",
    "BusState",
    "CommunicationError",
    "CycleBudget",
    "ExecutionError",
    "ExecutionFault",
    "Executor",
    "ExecutorSettings",
    "free_log_path",
    "HardwareError",
    "load_run_log",
    "open_port",
    "PlanRefused",
    "PortError",
    "RunLog",
    "RunSummary",
    "ServoBus",
    "USB_LATENCY_S",
]

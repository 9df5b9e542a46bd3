"""A Protocol 2.0 bus of emulated XM430-W350 servos on a pseudo-terminal.

`EmulatorProcess` loads on first use: its module is also run as a script (`python -m`), and
importing it here first would make that run load it twice."""

from typing import TYPE_CHECKING

from ...core.lazy_exports import lazy_exports
from .emulated_servo import EmulatedServo
from .emulator import BusEmulator
from .faults import Fault

if TYPE_CHECKING:
    from .emulator_process import EmulatorProcess, EmulatorProcessError

__all__ = ["BusEmulator", "EmulatedServo", "EmulatorProcess", "EmulatorProcessError", "Fault"]

__getattr__, __dir__ = lazy_exports(
    __name__, globals(), dict.fromkeys(("EmulatorProcess", "EmulatorProcessError"),
                                       "emulator_process"))

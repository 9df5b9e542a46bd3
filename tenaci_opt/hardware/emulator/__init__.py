"""A Protocol 2.0 bus of emulated XM430-W350 servos on a pseudo-terminal."""

from .emulated_servo import EmulatedServo
from .emulator import BusEmulator
from .emulator_process import EmulatorProcess, EmulatorProcessError
from .faults import Fault

__all__ = ["BusEmulator", "EmulatedServo", "EmulatorProcess", "EmulatorProcessError", "Fault"]

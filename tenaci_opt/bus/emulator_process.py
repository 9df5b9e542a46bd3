"""The bus emulator in a process of its own, with a proxy for what its client looks at.

A client that shares a process with the emulator shares its interpreter lock too: on a loaded
machine the servos then answer when the client's thread lets them, not when a real bus would.
In its own process the emulator keeps its own time, as the servos on a real bus do.
"""

from __future__ import annotations

import multiprocessing
from dataclasses import dataclass
from typing import Any

from ..errors import TenaciError
from .emulator import BusEmulator, Received

START_TIMEOUT_S = 60.0  # a fresh interpreter imports numpy: slow on a loaded machine
REPLY_TIMEOUT_S = 30.0


class EmulatorProcessError(TenaciError):
    """The emulator's process did not start or stopped answering."""


def _serve(connection, fields: dict[str, Any]):
    with BusEmulator(**fields) as emulator:
        connection.send(emulator.path)
        while True:
            method, args = connection.recv()
            if method == "stop":
                break
            connection.send(getattr(_Queries, method)(emulator, *args))
    connection.send(None)


class _Queries:
    """What the proxy may ask of the emulator."""

    @staticmethod
    def now(emulator: BusEmulator) -> float:
        return emulator.now()

    @staticmethod
    def present_ticks(emulator: BusEmulator, servo_id: int) -> int:
        return emulator.present_ticks(servo_id)

    @staticmethod
    def packets(emulator: BusEmulator, code: int | None) -> list[Received]:
        return emulator.packets(code)

    @staticmethod
    def value(emulator: BusEmulator, servo_id: int, name: str) -> int:
        return emulator.value(servo_id, name)


@dataclass(frozen=True)
class ServoView:
    """One emulated servo, read through the emulator's process."""

    bus: EmulatorProcess
    id: int

    def value(self, name: str) -> int:
        return self.bus._ask("value", self.id, name)

    @property
    def torque_on(self) -> bool:
        return self.value("torque_enable") == 1


class EmulatorProcess:
    """A `BusEmulator` (same fields) served from a child process; a context manager."""

    def __init__(self, **fields):
        self.fields = fields
        self.path = ""
        self._process = None
        self._connection = None

    def start(self) -> EmulatorProcess:
        context = multiprocessing.get_context("spawn")
        self._connection, child = context.Pipe()
        self._process = context.Process(target=_serve, args=(child, self.fields),
                                        name="bus-emulator", daemon=True)
        self._process.start()
        child.close()
        self.path = self._receive(START_TIMEOUT_S, "start")
        return self

    def stop(self):
        if self._process is None:
            return
        try:
            if self._process.is_alive():
                self._connection.send(("stop", ()))
                self._receive(REPLY_TIMEOUT_S, "stop")
        finally:
            self._process.join(timeout=REPLY_TIMEOUT_S)
            if self._process.is_alive():
                self._process.kill()
            self._connection.close()
            self._process = None

    def __enter__(self) -> EmulatorProcess:
        return self.start()

    def __exit__(self, *exc):
        self.stop()

    # -- what a client looks at, as on `BusEmulator` --------------------------------------

    @property
    def ids(self) -> tuple[int, ...]:
        return tuple(self.fields.get("ids", BusEmulator.ids))

    @property
    def servos(self) -> dict[int, ServoView]:
        return {i: ServoView(self, i) for i in self.ids}

    def now(self) -> float:
        return self._ask("now")

    def present_ticks(self, servo_id: int) -> int:
        return self._ask("present_ticks", servo_id)

    def packets(self, code: int | None = None) -> list[Received]:
        return self._ask("packets", code)

    # -- the pipe ------------------------------------------------------------------------

    def _ask(self, method: str, *args):
        if self._process is None:
            raise EmulatorProcessError(f"the emulator's process is not running (asked for "
                                       f"{method})")
        self._connection.send((method, args))
        return self._receive(REPLY_TIMEOUT_S, method)

    def _receive(self, timeout: float, what: str):
        if not self._connection.poll(timeout):
            code = self._process.exitcode
            raise EmulatorProcessError(
                f"the emulator's process did not answer '{what}' within {timeout:.0f} s"
                + ("" if code is None else f" (it exited with code {code})"))
        try:
            return self._connection.recv()
        except EOFError:
            raise EmulatorProcessError(f"the emulator's process ended during '{what}' (exit "
                                       f"code {self._process.exitcode})") from None

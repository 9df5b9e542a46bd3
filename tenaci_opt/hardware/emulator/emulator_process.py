"""The bus emulator in a process of its own, with a proxy for what its client looks at.

A client that shares a process with the emulator shares its interpreter lock too: on a loaded
machine the servos then answer when the client's thread lets them, not when a real bus would.
In its own process the emulator keeps its own time, as the servos on a real bus do.
"""

from __future__ import annotations

import os
import pickle
import select
import subprocess
import sys
from dataclasses import dataclass
from typing import Any

from ...core.errors import TenaciError
from .emulator import BusEmulator, Received

START_TIMEOUT_S = 60.0  # a fresh interpreter imports numpy: slow on a loaded machine
REPLY_TIMEOUT_S = 30.0


class EmulatorProcessError(TenaciError):
    """The emulator's process did not start or stopped answering."""


def _serve(requests, replies):
    """The child's side: the emulator's fields, then (method, args) requests, each answered
    with a pickled reply, until "stop"."""
    fields: dict[str, Any] = pickle.load(requests)
    with BusEmulator(**fields) as emulator:
        _send(replies, emulator.path)
        while True:
            method, args = pickle.load(requests)
            if method == "stop":
                break
            _send(replies, getattr(_Queries, method)(emulator, *args))
    _send(replies, None)


def _send(stream, value):
    pickle.dump(value, stream)
    stream.flush()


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
        self._process: subprocess.Popen | None = None

    def start(self) -> EmulatorProcess:
        # its own interpreter, started afresh: nothing of the client's main module runs there
        self._process = subprocess.Popen(
            [sys.executable, "-m", "tenaci_opt.hardware.emulator.emulator_process"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE)
        _send(self._process.stdin, self.fields)
        self.path = self._receive(START_TIMEOUT_S, "start")
        return self

    def stop(self):
        if self._process is None:
            return
        try:
            if self._process.poll() is None:
                _send(self._process.stdin, ("stop", ()))
                self._receive(REPLY_TIMEOUT_S, "stop")
        finally:
            try:
                self._process.wait(timeout=REPLY_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                self._process.kill()
                self._process.wait()
            for stream in (self._process.stdin, self._process.stdout):
                stream.close()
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
        _send(self._process.stdin, (method, args))
        return self._receive(REPLY_TIMEOUT_S, method)

    def _receive(self, timeout: float, what: str):
        assert self._process is not None and self._process.stdout is not None  # started
        ready, _, _ = select.select([self._process.stdout], [], [], timeout)
        if not ready:
            raise EmulatorProcessError(
                f"the emulator's process did not answer '{what}' within {timeout:.0f} s")
        try:
            return pickle.load(self._process.stdout)
        except EOFError:
            raise EmulatorProcessError(f"the emulator's process ended during '{what}' (exit "
                                       f"code {self._process.wait()})") from None


if __name__ == "__main__":
    # the replies go on a copy of stdout; anything printed goes to stderr instead
    channel = os.fdopen(os.dup(sys.stdout.fileno()), "wb")
    sys.stdout = sys.stderr
    _serve(sys.stdin.buffer, channel)

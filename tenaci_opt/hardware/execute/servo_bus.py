"""The servos as the executor talks to them: the Dynamixel SDK's packet handler (Protocol
2.0) on an open port, with bounded retries, typed errors, and the hardware alert checked on
every status packet."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from dynamixel_sdk import COMM_SUCCESS, GroupSyncWrite, PacketHandler, PortHandler

from .. import control_table as table
from ..packets import ALERT
from .errors import CommunicationError, ExecutionError, HardwareError

# One sync read covers Moving (122) to Present Position (132-135).
STATE_ADDRESS, STATE_LENGTH = 122, 14
# After a try that failed, the line must stay quiet this long (up to DRAIN_MAX_S) before the
# next instruction, and what came meanwhile is thrown away: the SDK takes any reply from the
# right servo id, so a late reply would be read as the answer to the next instruction.
QUIET_S, DRAIN_MAX_S = 0.02, 0.2


@dataclass(frozen=True)
class BusState:
    """What one sync read returned, per servo asked (in that order)."""

    ids: tuple[int, ...]
    reply_t: np.ndarray  # (n,) s (monotonic) each servo's reply was in: about when it was read
    moving: np.ndarray  # (n,) bool
    velocity: np.ndarray  # (n,) rad/s
    ticks: np.ndarray  # (n,) Present Position
    current: np.ndarray | None = None  # (n,) Present Current, in its units (2.69 mA)


def _signed(value: int, size: int) -> int:
    return int.from_bytes(int(value).to_bytes(size, "little"), "little", signed=True)


class ServoBus:
    def __init__(self, port: PortHandler, names: dict[int, str], retries: int = 3,
                 clock: Callable[[], float] | None = None,
                 on_retry: Callable[[int | None, str], None] | None = None):
        self.port = port
        self.packets = PacketHandler(2.0)
        self.names = names
        self.retries = retries
        self.clock = clock or time.monotonic
        self.on_retry = on_retry or (lambda servo_id, what: None)
        self._sync_writers: dict[str, GroupSyncWrite] = {}

    def name(self, servo_id: int) -> str:
        label = self.names.get(servo_id)
        return f"servo {servo_id} ({label})" if label else f"servo {servo_id}"

    def drain(self):
        """Wait until the line has been quiet for QUIET_S, throwing away what arrives."""
        deadline = time.monotonic() + DRAIN_MAX_S
        while True:
            self.port.clearPort()
            time.sleep(QUIET_S)
            if not self.port.getBytesAvailable() or time.monotonic() >= deadline:
                self.port.clearPort()
                return

    def _tried(self, call, what: str):
        """call() -> (value, comm result, error byte, the servo that did not answer or None),
        tried up to retries + 1 times: each failure reported, the line drained before each
        retry and after a success that needed one (the failed tries' replies may still come).
        (value, error byte); CommunicationError after the last try."""
        for attempt in range(self.retries + 1):
            value, result, error, failed = call()
            if result == COMM_SUCCESS:
                if attempt:
                    self.drain()
                return value, error
            self.on_retry(failed, f"{what}: {self.packets.getTxRxResult(result)}")
            if attempt < self.retries:
                self.drain()
        who = self.name(failed) if failed is not None else "the bus"
        raise CommunicationError(failed, f"{who} {what}: no valid reply after "
                                         f"{self.retries + 1} tries "
                                         f"({self.packets.getTxRxResult(result)})")

    def _transact(self, servo_id: int, what: str, call):
        """call() -> (value, comm result, error byte), retried on communication failures;
        raises on a hardware alert or a refused instruction."""
        value, error = self._tried(lambda: (*call(), servo_id), what)
        self._check_error(servo_id, error, what)
        return value

    def _check_error(self, servo_id: int, error: int, what: str):
        if error & ALERT:
            self.raise_hardware_error(servo_id)
        if error & ~ALERT:
            raise ExecutionError(f"{self.name(servo_id)} refused {what}: "
                                 f"{self.packets.getRxPacketError(error)}")

    def raise_hardware_error(self, servo_id: int):
        """A reply carried the alert bit: which error it is (Hardware Error Status, read with
        the same retries as any read; the alert itself is expected here)."""
        address = table.item("hardware_error_status").address
        try:
            bits, _ = self._tried(lambda: (*self.packets.read1ByteTxRx(self.port, servo_id,
                                                                       address), servo_id),
                                  "reading hardware_error_status")
            what = table.describe_hardware_error(bits)
        except CommunicationError:
            bits, what = 0, "its Hardware Error Status could not be read"
        raise HardwareError(servo_id, bits, f"{self.name(servo_id)} reports a hardware error: "
                                            f"{what}; it has shut down (torque off) until it "
                                            "is rebooted")

    # -- single servos -------------------------------------------------------------------

    def ping(self, servo_id: int) -> int | None:
        """The servo's model number, or None if it does not answer."""
        try:
            model, _ = self._tried(lambda: (*self.packets.ping(self.port, servo_id), servo_id),
                                   "ping")
        except CommunicationError:
            return None
        return model

    def read(self, servo_id: int, name: str) -> int:
        entry = table.item(name)
        reader = {1: self.packets.read1ByteTxRx, 2: self.packets.read2ByteTxRx,
                  4: self.packets.read4ByteTxRx}[entry.size]
        value = self._transact(servo_id, f"reading {name}",
                               lambda: reader(self.port, servo_id, entry.address))
        return _signed(value, entry.size) if entry.signed else value

    def write(self, servo_id: int, name: str, value: int):
        entry = table.item(name)
        writer = {1: self.packets.write1ByteTxRx, 2: self.packets.write2ByteTxRx,
                  4: self.packets.write4ByteTxRx}[entry.size]
        raw = int(value) & ((1 << (8 * entry.size)) - 1)
        self._transact(servo_id, f"writing {name} = {value}",
                       lambda: (None, *writer(self.port, servo_id, entry.address, raw)))

    def write_together(self, servo_id: int, values: list[tuple[str, int]]):
        """One Write of registers that lie next to each other in the control table, in
        address order (one transaction for what would take several)."""
        entries = [table.item(name) for name, _ in values]
        for before, after in zip(entries, entries[1:], strict=False):
            if before.address + before.size != after.address:
                raise ValueError(f"{before.name} and {after.name} are not next to each other")
        data = b"".join((int(value) & ((1 << (8 * e.size)) - 1)).to_bytes(e.size, "little")
                        for e, (_, value) in zip(entries, values, strict=True))
        what = ", ".join(f"{name} = {value}" for name, value in values)
        self._transact(servo_id, f"writing {what}", lambda: (None, *self.packets.writeTxRx(
            self.port, servo_id, entries[0].address, len(data), list(data))))

    def reboot(self, servo_id: int):
        self._transact(servo_id, "rebooting", lambda: (None, *self.packets.reboot(self.port,
                                                                                   servo_id)))

    # -- groups --------------------------------------------------------------------------

    def sync_write(self, name: str, values: dict[int, int]):
        """One Sync Write of `name` to several servos (no replies: it cannot be retried by
        acknowledgement; a failure here is the port's)."""
        entry = table.item(name)
        writer = self._sync_writers.get(name)
        if writer is None:
            writer = self._sync_writers[name] = GroupSyncWrite(self.port, self.packets,
                                                               entry.address, entry.size)
        for servo_id, value in values.items():
            data = list((int(value) & ((1 << (8 * entry.size)) - 1)).to_bytes(entry.size,
                                                                               "little"))
            if not writer.changeParam(servo_id, data):
                writer.addParam(servo_id, data)
        result = writer.txPacket()
        if result != COMM_SUCCESS:
            raise CommunicationError(None, f"sync write of {name}: "
                                           f"{self.packets.getTxRxResult(result)}")

    def read_state(self, ids: Sequence[int]) -> BusState:
        """Moving, Present Velocity and Present Position of `ids`, in one Sync Read (the
        SDK's instruction and per-servo receive, keeping each reply's error byte)."""
        ids = tuple(ids)

        def sync_read():
            result = self.packets.syncReadTx(self.port, STATE_ADDRESS, STATE_LENGTH, list(ids),
                                             len(ids), False)
            if result != COMM_SUCCESS:
                return None, result, 0, None
            replies = []
            for servo_id in ids:
                data, result, error = self.packets.readRx(self.port, servo_id, STATE_LENGTH)
                if result != COMM_SUCCESS:
                    return None, result, 0, servo_id
                replies.append((servo_id, bytes(data), error, self.clock()))
            return replies, result, 0, None

        replies, _ = self._tried(sync_read, "sync read")
        for servo_id, _, error, _ in replies:
            self._check_error(servo_id, error, "the state read")
        moving = np.array([data[0] for _, data, _, _ in replies], bool)
        velocity = np.array([int.from_bytes(data[6:10], "little", signed=True)
                             for _, data, _, _ in replies], float)
        ticks = np.array([int.from_bytes(data[10:14], "little", signed=True)
                          for _, data, _, _ in replies], np.int64)
        current = np.array([int.from_bytes(data[4:6], "little", signed=True)
                            for _, data, _, _ in replies], float)
        reply_t = np.array([t for *_, t in replies])
        return BusState(ids, reply_t, moving, velocity * table.RAD_S_PER_VELOCITY_UNIT, ticks,
                        current)

    def wait_still(self, ids: Sequence[int], timeout: float, interval: float
                   ) -> BusState | None:
        """Read `ids` every `interval` until they stand still: Moving clear and no tick
        changed by more than 1 since the read before (Moving clears below its threshold
        speed, while a loop still settles). Their state then; None if they do not within
        `timeout`, or cannot be read."""
        deadline = self.clock() + timeout
        previous = None
        while self.clock() < deadline:
            try:
                state = self.read_state(ids)
            except (ExecutionError, OSError):
                return None
            if previous is not None and not np.any(state.moving) \
                    and np.abs(state.ticks - previous).max() <= 1:
                return state
            previous = state.ticks
            time.sleep(interval)
        return None

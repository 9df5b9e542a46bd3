"""The servos as the executor talks to them: the Dynamixel SDK's packet handler (Protocol
2.0) on an open port, with bounded retries, typed errors, and the hardware alert checked on
every status packet.

The SDK takes any status packet from the right servo id as the reply. A reply that comes
after its timeout would then answer the next instruction instead, so the reply to a read or a
write must also be as long as the instruction asks: one of another length is passed over.
(Pings, made at bring-up, and reboots keep the SDK's own exchange.)"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from dynamixel_sdk import (
    COMM_RX_TIMEOUT,
    COMM_SUCCESS,
    GroupSyncWrite,
    PacketHandler,
    PortHandler,
)
from dynamixel_sdk.protocol2_packet_handler import (
    PKT_ERROR,
    PKT_ID,
    PKT_LENGTH_H,
    PKT_LENGTH_L,
    PKT_PARAMETER0,
)

from .. import control_table as table
from ..packets import ALERT
from .errors import CommunicationError, ExecutionError, HardwareError

# One sync read covers Moving (122) to Present Position (132-135).
STATE_ADDRESS, STATE_LENGTH = 122, 14
STATUS_OVERHEAD = 4  # a status packet's LENGTH beyond its parameters: instruction, error, CRC
# A reply not in by its timeout is waited for this much longer before the instruction is sent
# again: a late reply then costs only its lateness, and leaves none behind for the next read.
LATE_GRACE_MS = 20.0
# After a success that needed retries, the failed tries' own replies may still come: the line
# must be quiet this long (waiting at most RESYNC_MAX_S) before the next instruction.
QUIET_S, RESYNC_MAX_S = 0.02, 0.2
WRITE_REPLY_BYTES = 11  # what the SDK waits for after a write: a status with no parameters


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


def _raw(value: int, size: int) -> bytes:
    """`value` as the register's `size` bytes, little-endian; a negative one in two's
    complement."""
    return (int(value) & ((1 << (8 * size)) - 1)).to_bytes(size, "little")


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

    def _reply(self, servo_id: int, params: int) -> tuple[bytes, int, int]:
        """(parameters, comm result, error byte) of `servo_id`'s status packet with `params`
        parameter bytes; packets of other servos or lengths are passed over."""
        graced = False
        while True:
            packet, result = self.packets.rxPacket(self.port, False)
            if result == COMM_RX_TIMEOUT and not graced:
                self.port.setPacketTimeoutMillis(LATE_GRACE_MS)
                graced = True
                continue
            if result != COMM_SUCCESS:
                return b"", result, 0
            length = packet[PKT_LENGTH_L] | packet[PKT_LENGTH_H] << 8
            if packet[PKT_ID] == servo_id and length == params + STATUS_OVERHEAD:
                return (bytes(packet[PKT_PARAMETER0 + 1:PKT_PARAMETER0 + 1 + params]), result,
                        packet[PKT_ERROR])

    def _read_once(self, servo_id: int, address: int, size: int) -> tuple[int, int, int]:
        """(unsigned value, comm result, error byte) of one Read."""
        result = self.packets.readTx(self.port, servo_id, address, size)
        if result != COMM_SUCCESS:
            return 0, result, 0
        data, result, error = self._reply(servo_id, size)
        return int.from_bytes(data, "little"), result, error

    def _write_once(self, servo_id: int, address: int, data: bytes) -> tuple[None, int, int]:
        """(None, comm result, error byte) of one Write."""
        result = self.packets.writeTxOnly(self.port, servo_id, address, len(data), list(data))
        if result != COMM_SUCCESS:
            return None, result, 0
        self.port.setPacketTimeout(WRITE_REPLY_BYTES)
        _, result, error = self._reply(servo_id, 0)
        return None, result, error

    def _resync(self):
        """Throw away what comes until the line has been quiet for QUIET_S: a busy host or
        servo that answered late would otherwise answer each next read a cycle behind."""
        deadline = time.monotonic() + RESYNC_MAX_S
        while True:
            self.port.clearPort()
            time.sleep(QUIET_S)
            if not self.port.getBytesAvailable() or time.monotonic() >= deadline:
                self.port.clearPort()
                return

    def _tried(self, call, what: str):
        """call() -> (value, comm result, error byte, the servo that did not answer or None),
        tried up to retries + 1 times, each failure reported, and the line resynchronised
        after a success that needed a retry. (value, error byte); CommunicationError after
        the last try."""
        for attempt in range(self.retries + 1):
            value, result, error, failed = call()
            if result == COMM_SUCCESS:
                if attempt:
                    self._resync()
                return value, error
            self.on_retry(failed, f"{what}: {self.packets.getTxRxResult(result)}")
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
            bits, _ = self._tried(lambda: (*self._read_once(servo_id, address, 1), servo_id),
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
        value = self._transact(servo_id, f"reading {name}",
                               lambda: self._read_once(servo_id, entry.address, entry.size))
        return _signed(value, entry.size) if entry.signed else value

    def write(self, servo_id: int, name: str, value: int):
        entry = table.item(name)
        raw = _raw(value, entry.size)
        self._transact(servo_id, f"writing {name} = {value}",
                       lambda: self._write_once(servo_id, entry.address, raw))

    def write_together(self, servo_id: int, values: list[tuple[str, int]]):
        """One Write of registers that lie next to each other in the control table, in
        address order (one transaction for what would take several)."""
        entries = [table.item(name) for name, _ in values]
        for before, after in zip(entries, entries[1:], strict=False):
            if before.address + before.size != after.address:
                raise ValueError(f"{before.name} and {after.name} are not next to each other")
        data = b"".join(_raw(value, e.size)
                        for e, (_, value) in zip(entries, values, strict=True))
        what = ", ".join(f"{name} = {value}" for name, value in values)
        self._transact(servo_id, f"writing {what}",
                       lambda: self._write_once(servo_id, entries[0].address, data))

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
            data = list(_raw(value, entry.size))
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
                data, result, error = self._reply(servo_id, STATE_LENGTH)
                if result != COMM_SUCCESS:
                    return None, result, 0, servo_id
                replies.append((servo_id, data, error, self.clock()))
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

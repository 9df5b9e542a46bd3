"""A Protocol 2.0 bus of emulated servos on a pseudo-terminal.

The emulator opens a pty pair (`os.openpty`) and serves the slave end's path, which any
Protocol 2.0 host (the Dynamixel SDK, DYNAMIXEL Wizard) opens like a USB adapter. A thread
reads instruction packets from the master end and answers as the servos would: ping, read,
write, sync read and write, bulk read and write, reboot; with status packets that carry the
error numbers and the hardware alert bit. Replies come after the servo's Return Delay Time and
the bytes' time at the bus's baud rate, so timing is that of a real bus. Between packets the
servos move by the servo model as real time passes; given the arm, gravity loads the joint
servos at the pose they stand in, as it loads the real arm's.
"""

from __future__ import annotations

import json
import os
import select
import sys
import threading
import time
import tty
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...robot.arm import Arm
from ...robot.gripper import servo_angle_from_opening
from ...robot.servo_map import CENTER_TICK
from ...servo import ServoParams
from ...servo.gripper_motion import contact_opening, gripper_params
from ...servo.loads import joint_loads
from ...world.scene import CUBE_SIZE
from ..packets import (
    ALERT,
    ERROR_CRC,
    ERROR_DATA_LENGTH,
    ERROR_INSTRUCTION,
    Instruction,
    PacketReader,
    status_packet,
)
from .emulated_servo import RAD_PER_TICK, EmulatedServo
from .faults import LATE_S, Fault

BROADCAST = 0xFE
PING, READ, WRITE, REBOOT = 0x01, 0x02, 0x03, 0x08
SYNC_READ, SYNC_WRITE, BULK_READ, BULK_WRITE = 0x82, 0x83, 0x92, 0x93
BITS_PER_BYTE = 10
TICK_S = 0.002  # the emulator's idle wake-up: servos move on between packets
LOAD_PERIOD_S = 0.01  # between updates of gravity's torques: they change with the pose only
SWITCH_INTERVAL_S = 0.0002


@dataclass
class Received:
    """An instruction packet as it arrived, and when (s on the emulator's clock)."""

    t: float
    packet: Instruction


@dataclass
class _ReplyFaults:
    drop: int = 0
    corrupt: int = 0
    late: int = 0
    vanished: bool = False


@dataclass
class BusEmulator:
    """Servos `ids` on a pty; `start_ticks` their initial positions (default centre)."""

    ids: tuple[int, ...] = (11, 12, 13, 14, 15)
    baud_rate: int = 1_000_000
    params: ServoParams = field(default_factory=ServoParams)
    faults: tuple[Fault, ...] = ()
    start_ticks: dict[int, int] = field(default_factory=dict)
    keep_packets: bool = True
    record: str | Path | None = None  # a file to log every instruction packet to (JSON lines)
    # the arm the joint servos move: with it, gravity loads them as it loads the real arm
    arm: Arm | None = None
    # m across what the gripper (`gripper_id`) closes on: its fingers stop on the faces and
    # squeeze. One width for every closing, or one per closing in turn (a task's objects);
    # None: they close on nothing. A closing whose goal lies short of the faces touches none.
    grip_width: float | tuple[float, ...] | None = CUBE_SIZE
    gripper_id: int = 15

    def __post_init__(self):
        self.t0 = time.monotonic()
        # the servos in id order are the joints in order, for parameters given per joint
        self.servos = {i: EmulatedServo(i, 0.0, self.start_ticks.get(i, CENTER_TICK),
                                        gripper_params(self.params) if i == self.gripper_id
                                        else self.params.for_joint(k))
                       for k, i in enumerate(self.ids)}
        self._widths = list(self.grip_width) if isinstance(self.grip_width, (tuple, list)) \
            else None
        self.received: list[Received] = []
        self.motion_start: float | None = None  # first Goal Position with torque on
        self._pending = sorted(self.faults, key=lambda f: f.at)
        self._reply_faults = {i: _ReplyFaults() for i in self.ids}
        self._master = self._slave = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._record = None
        self._outbox: list[bytes] = []
        self._outbox_delay = 0.0
        self._loaded_at = -LOAD_PERIOD_S
        self.path = ""

    # -- lifecycle -----------------------------------------------------------------------

    def start(self) -> BusEmulator:
        # In one process with its client (tests, notebooks), the client's SDK polls the port
        # in a busy loop that holds the GIL for the whole switch interval (5 ms): the servos
        # would answer that late. A short interval while the emulator runs keeps them timely.
        self._switch_interval = sys.getswitchinterval()
        sys.setswitchinterval(SWITCH_INTERVAL_S)
        self._record = open(self.record, "w", encoding="utf-8") if self.record else None
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        self.path = os.ttyname(self._slave)
        self._thread = threading.Thread(target=self._serve, name="bus-emulator", daemon=True)
        self._thread.start()
        return self

    def stop(self):
        self._stop.set()
        if self._thread:
            self._thread.join(timeout=2)
        for fd in (self._master, self._slave):
            if fd is not None:
                os.close(fd)
        self._master = self._slave = None
        sys.setswitchinterval(self._switch_interval)
        if self._record is not None:
            self._record.close()

    def __enter__(self) -> BusEmulator:
        return self.start()

    def __exit__(self, *exc):
        self.stop()

    def now(self) -> float:
        return time.monotonic() - self.t0

    # -- what tests look at --------------------------------------------------------------

    def present_ticks(self, servo_id: int) -> int:
        with self._lock:
            self.servos[servo_id].refresh(self.now())
            return self.servos[servo_id].value("present_position")

    def value(self, servo_id: int, name: str) -> int:
        """A control-table item of one servo, as it stands now."""
        with self._lock:
            self.servos[servo_id].refresh(self.now())
            return self.servos[servo_id].value(name)

    def packets(self, code: int | None = None) -> list[Received]:
        with self._lock:
            return [r for r in self.received if code is None or r.packet.code == code]

    # -- the serving loop ----------------------------------------------------------------

    def _serve(self):
        reader = PacketReader()
        while not self._stop.is_set():
            try:
                ready, _, _ = select.select([self._master], [], [], TICK_S)
                if ready:
                    reader.feed(os.read(self._master, 4096))
            except OSError:  # the pty was closed under us
                return
            with self._lock:
                while (packet := reader.next()) is not None:
                    self._handle(packet)
                now = self.now()
                self._inject(now)
                for servo in self.servos.values():
                    servo.refresh(now)
                # between packets only, so that working the loads out never delays a reply
                if not ready and now - self._loaded_at >= LOAD_PERIOD_S:
                    self._load(now)

    def _load(self, now: float):
        """Gravity on the joint servos, at the pose they stand in now."""
        self._loaded_at = now
        if self.arm is None:
            return
        joints = self.arm.servos.joint_ids
        if not joints or any(i not in self.servos for i in joints):
            return
        ticks = [self.servos[i].value("present_position") for i in joints]
        q = self.arm.servos.from_ticks(np.array(ticks))
        torque = joint_loads(self.arm, q[None], [now], self.params)[0]
        for i, load in zip(joints, torque, strict=True):
            self.servos[i].dynamics.load = np.array([load])

    def _inject(self, now: float):
        if self.motion_start is None:
            return
        while self._pending and self.motion_start + self._pending[0].at <= now:
            fault = self._pending.pop(0)
            servo = self.servos.get(fault.servo)
            if servo is None:
                continue
            replies = self._reply_faults[fault.servo]
            if fault.kind == "drop":
                replies.drop += fault.count
            elif fault.kind == "crc":
                replies.corrupt += fault.count
            elif fault.kind == "late":
                replies.late += fault.count
            elif fault.kind == "vanish":
                replies.vanished = True
            elif fault.kind == "stall":
                servo.stall(now)
            else:
                servo.raise_hardware_error(now, fault.hardware_bits)

    def _wire_time(self, n_bytes: int) -> float:
        return n_bytes * BITS_PER_BYTE / self.baud_rate

    def _reply(self, servo: EmulatedServo, error: int, params: bytes = b"",
               kind: str = "write"):
        """Send a status packet after the servo's return delay and its bytes' wire time
        (Status Return Level 0: to pings only; 1: to pings and reads; 2: to everything)."""
        replies = self._reply_faults[servo.id]
        level = servo.value("status_return_level")
        wanted = kind == "ping" or level >= 2 or (level == 1 and kind == "read")
        if replies.vanished or not wanted:
            return
        if replies.drop:
            replies.drop -= 1
            return
        corrupt = replies.corrupt > 0
        replies.corrupt -= int(corrupt)
        late = replies.late > 0
        replies.late -= int(late)
        if servo.hardware_error:
            error |= ALERT
        packet = status_packet(servo.id, error, params, corrupt_crc=corrupt)
        self._outbox.append(packet)
        self._outbox_delay += servo.value("return_delay_time") * 2e-6 + self._wire_time(
            len(packet)) + LATE_S * late

    def _send_replies(self):
        """The replies of one instruction, when the last would have left the bus (one sleep:
        a sleep per reply would add the host's scheduling overhead to each)."""
        if self._outbox:
            time.sleep(self._outbox_delay)
            os.write(self._master, b"".join(self._outbox))
        self._outbox, self._outbox_delay = [], 0.0

    def _listening(self, servo_id: int) -> bool:
        return servo_id in self.servos and not self._reply_faults[servo_id].vanished

    def _handle(self, packet: Instruction):
        now = self.now()
        if self.keep_packets:
            self.received.append(Received(now, packet))
        if self._record is not None:
            self._record.write(json.dumps({"t": round(now, 6), "id": packet.id,
                                           "code": packet.code, "raw": packet.raw.hex()})
                               + "\n")
            self._record.flush()
        time.sleep(self._wire_time(len(packet.raw)))  # the instruction's own bytes on the bus
        now = self.now()
        if not packet.crc_ok:
            if self._listening(packet.id):
                self._reply(self.servos[packet.id], ERROR_CRC)
            self._send_replies()
            return
        handler = {PING: self._ping, READ: self._read, WRITE: self._write,
                   REBOOT: self._reboot, SYNC_READ: self._sync_read,
                   SYNC_WRITE: self._sync_write, BULK_READ: self._bulk_read,
                   BULK_WRITE: self._bulk_write}.get(packet.code)
        if handler is None:
            if self._listening(packet.id):
                self._reply(self.servos[packet.id], ERROR_INSTRUCTION)
            self._send_replies()
            return
        handler(now, packet)
        self._send_replies()

    def _targets(self, servo_id: int) -> list[EmulatedServo]:
        if servo_id == BROADCAST:
            return [s for i, s in sorted(self.servos.items()) if self._listening(i)]
        return [self.servos[servo_id]] if self._listening(servo_id) else []

    def _ping(self, now: float, packet: Instruction):
        for servo in self._targets(packet.id):
            model = servo.value("model_number")
            self._reply(servo, 0, bytes([model & 0xFF, model >> 8,
                                         servo.value("firmware_version")]), kind="ping")

    def _read(self, now: float, packet: Instruction):
        if packet.id == BROADCAST:
            return
        for servo in self._targets(packet.id):
            if len(packet.params) != 4:
                self._reply(servo, ERROR_DATA_LENGTH)
                continue
            address, length = _word(packet.params, 0), _word(packet.params, 2)
            error, data = servo.read(now, address, length)
            self._reply(servo, error, data, kind="read")

    def _write(self, now: float, packet: Instruction):
        for servo in self._targets(packet.id):
            if len(packet.params) < 3:
                error = ERROR_DATA_LENGTH
            else:
                address = _word(packet.params, 0)
                error = servo.write(now, address, packet.params[2:])
                self._note_motion(now, servo, address, len(packet.params) - 2)
                length = len(packet.params) - 2
                if servo.id == self.gripper_id and not error and address <= 119 \
                        and address + length > 116:  # a Goal Position
                    self._grip(servo)
            if packet.id != BROADCAST:
                self._reply(servo, error)

    def _grip(self, servo: EmulatedServo):
        """After a gripper goal: closing, the fingers meet the next object's faces if the
        goal lies past them; opening, they let go of what they held."""
        now = servo.dynamics.profile.state(servo.dynamics.t)[0][0]  # the profile's start
        target = (servo.value("goal_position") - CENTER_TICK) * RAD_PER_TICK
        if target <= now:  # opening (or holding): nothing in the way
            servo.dynamics.stop_above[0] = np.inf
            return
        width = self.grip_width if self._widths is None else (
            self._widths[0] if self._widths else None)
        if not isinstance(width, float | int):
            return
        faces = servo_angle_from_opening(contact_opening(width))
        if faces < target:
            servo.dynamics.stop_above[0] = faces
            if self._widths:
                self._widths.pop(0)

    def _reboot(self, now: float, packet: Instruction):
        for servo in self._targets(packet.id):
            servo.reboot(now)
            if packet.id != BROADCAST:
                self._reply(servo, 0)

    def _sync_read(self, now: float, packet: Instruction):
        address, length = _word(packet.params, 0), _word(packet.params, 2)
        for servo_id in packet.params[4:]:  # each answers in the order asked
            if self._listening(servo_id):
                error, data = self.servos[servo_id].read(self.now(), address, length)
                self._reply(self.servos[servo_id], error, data, kind="read")

    def _sync_write(self, now: float, packet: Instruction):
        address, length = _word(packet.params, 0), _word(packet.params, 2)
        body = packet.params[4:]
        for k in range(0, len(body) - length, length + 1):
            servo_id, data = body[k], body[k + 1:k + 1 + length]
            if self._listening(servo_id) and len(data) == length:
                self.servos[servo_id].write(now, address, data)
                self._note_motion(now, self.servos[servo_id], address, length)

    def _bulk_read(self, now: float, packet: Instruction):
        body = packet.params
        for k in range(0, len(body) - 4, 5):
            servo_id, address, length = body[k], _word(body, k + 1), _word(body, k + 3)
            if self._listening(servo_id):
                error, data = self.servos[servo_id].read(self.now(), address, length)
                self._reply(self.servos[servo_id], error, data, kind="read")

    def _bulk_write(self, now: float, packet: Instruction):
        body, k = packet.params, 0
        while k + 5 <= len(body):
            servo_id, address, length = body[k], _word(body, k + 1), _word(body, k + 3)
            data = body[k + 5:k + 5 + length]
            if self._listening(servo_id) and len(data) == length:
                self.servos[servo_id].write(now, address, data)
                self._note_motion(now, self.servos[servo_id], address, length)
            k += 5 + length

    def _note_motion(self, now: float, servo: EmulatedServo, address: int, length: int):
        if self.motion_start is None and servo.torque_on and address <= 116 < address + length:
            self.motion_start = now


def _word(data: bytes, at: int) -> int:
    return data[at] | (data[at + 1] << 8)

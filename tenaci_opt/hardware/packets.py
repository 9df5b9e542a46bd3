"""Protocol 2.0 packets on the servo side of the bus: finding instruction packets in the byte
stream and building status packets.

The CRC-16 and the byte stuffing are the Dynamixel SDK's own (`Protocol2PacketHandler`), so
the emulator and the executor can only agree for the right reason: both follow the SDK.

Layout (e-Manual): FF FF FD 00 | ID | LEN_L LEN_H | INST | PARAMS... | CRC_L CRC_H, where LEN
counts INST, PARAMS and the CRC; a status packet's INST is 0x55 and its first parameter is
the error byte. Inside LEN, every FF FF FD is sent as FF FF FD FD.
"""

from __future__ import annotations

from dataclasses import dataclass

from dynamixel_sdk import Protocol2PacketHandler
from dynamixel_sdk.robotis_def import DXL_HIBYTE, DXL_LOBYTE

HEADER = b"\xff\xff\xfd\x00"
INST_STATUS = 0x55
# error numbers of a status packet (bit 7 is the hardware alert)
ERROR_RESULT_FAIL = 1
ERROR_INSTRUCTION = 2
ERROR_CRC = 3
ERROR_DATA_RANGE = 4
ERROR_DATA_LENGTH = 5
ERROR_DATA_LIMIT = 6
ERROR_ACCESS = 7
ALERT = 0x80

_SDK = Protocol2PacketHandler()


@dataclass(frozen=True)
class Instruction:
    """One instruction packet as received: its id, instruction code and parameters
    (unstuffed), its raw bytes, and whether its CRC checked out."""

    id: int
    code: int
    params: bytes
    raw: bytes
    crc_ok: bool = True


def crc16(data: bytes) -> int:
    return _SDK.updateCRC(0, list(data), len(data))


class PacketReader:
    """Accumulates bytes from the line and yields whole instruction packets."""

    def __init__(self):
        self.buffer = bytearray()

    def feed(self, data: bytes):
        self.buffer += data

    def next(self) -> Instruction | None:
        """The next whole packet, or None until more bytes arrive."""
        while True:
            start = self.buffer.find(HEADER)
            if start < 0:
                del self.buffer[:max(0, len(self.buffer) - 3)]  # keep a split header
                return None
            del self.buffer[:start]
            if len(self.buffer) < 7:
                return None
            length = self.buffer[5] | (self.buffer[6] << 8)
            if length < 3 or length > 1024:  # not a real header: skip it
                del self.buffer[:1]
                continue
            total = 7 + length
            if len(self.buffer) < total:
                return None
            raw = bytes(self.buffer[:total])
            del self.buffer[:total]
            crc_ok = crc16(raw[:-2]) == raw[-2] | (raw[-1] << 8)
            packet = raw
            if crc_ok:
                unstuffed = _SDK.removeStuffing(list(raw))
                packet = bytes(unstuffed[:7 + (unstuffed[5] | (unstuffed[6] << 8))])
            return Instruction(packet[4], packet[7], packet[8:-2], raw, crc_ok)


def status_packet(servo_id: int, error: int, params: bytes = b"",
                  corrupt_crc: bool = False) -> bytes:
    """A status packet from `servo_id`, stuffed and with its CRC (deliberately wrong with
    `corrupt_crc`, for fault injection)."""
    length = len(params) + 4  # INST, ERR, CRC
    packet = [0xFF, 0xFF, 0xFD, 0x00, servo_id, DXL_LOBYTE(length), DXL_HIBYTE(length),
              INST_STATUS, error, *params, 0, 0]
    packet = _SDK.addStuffing(packet)
    total = 7 + (packet[5] | (packet[6] << 8))
    crc = crc16(bytes(packet[:total - 2])) ^ (0xFFFF if corrupt_crc else 0)
    packet[total - 2], packet[total - 1] = DXL_LOBYTE(crc), DXL_HIBYTE(crc)
    return bytes(packet[:total])

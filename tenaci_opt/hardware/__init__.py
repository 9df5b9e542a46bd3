"""The Dynamixel side: the Protocol 2.0 packets and control table shared by the executor
(`hardware.execute`) and the emulated bus (`hardware.emulator`)."""

from .control_table import ITEMS, Item, describe_hardware_error, item
from .packets import Instruction, PacketReader, crc16, status_packet

__all__ = [
    "crc16",
    "describe_hardware_error",
    "Instruction",
    "Item",
    "item",
    "ITEMS",
    "PacketReader",
    "status_packet",
]

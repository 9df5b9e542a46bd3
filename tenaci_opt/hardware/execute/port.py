"""Opening the serial port through the Dynamixel SDK, with one clear error for each way it
can fail: no such port, no permission, busy (another program holds it), a baud rate the SDK
does not accept.

The SDK waits for a reply up to the packet's bytes plus twice a 16 ms USB latency timer (the
FTDI default). ROBOTIS advises setting the adapter's timer to 1 ms; the port here reads the
timer the adapter really has (Linux sysfs; a pty has none, so 1 ms) and waits for that, but
for no less than `MIN_TIMER_MS` (the servos' return delays and the host's scheduling need some
room): a dropped reply then costs about 10 ms, not 34."""

from __future__ import annotations

import errno
import fcntl
import os
import select

import serial
from dynamixel_sdk import PortHandler

from .errors import PortError

_CANDIDATE_RATES = (9600, 19200, 38400, 57600, 115200, 230400, 460800, 500000, 576000, 921600,
                    1000000, 1152000, 2000000, 2500000, 3000000, 3500000, 4000000, 4500000)


MIN_TIMER_MS = 4.0
READ_WAIT_S = 0.001


class TimedPortHandler(PortHandler):
    """The SDK's PortHandler with the reply timeout of the adapter's own latency timer."""

    def __init__(self, port_name: str, latency_timer_ms: float):
        super().__init__(port_name)
        self.latency_timer_ms = latency_timer_ms

    def readPort(self, length):  # noqa: N802 (the SDK's name)
        # The SDK calls this in a loop until its timeout: wait up to a millisecond for bytes
        # instead of spinning, which leaves the CPU (and the GIL) to everything else.
        if not self.ser.in_waiting:
            select.select([self.ser.fileno()], [], [], READ_WAIT_S)
        return self.ser.read(length)

    def setPacketTimeout(self, packet_length):  # noqa: N802 (the SDK's name)
        self.packet_start_time = self.getCurrentTime()
        self.packet_timeout = (self.tx_time_per_byte * packet_length
                               + 2.0 * max(self.latency_timer_ms, MIN_TIMER_MS) + 2.0)


def usb_latency_timer_ms(path: str) -> float:
    """The USB serial adapter's latency timer (ms) from sysfs; 1 where there is none."""
    device = os.path.basename(os.path.realpath(path))
    timer = f"/sys/bus/usb-serial/devices/{device}/latency_timer"
    try:
        with open(timer, encoding="ascii") as handle:
            return float(handle.read().strip())
    except (OSError, ValueError):
        return 1.0


def sdk_baud_rates() -> tuple[int, ...]:
    """The rates the SDK's PortHandler accepts."""
    probe = PortHandler("")
    return tuple(rate for rate in _CANDIDATE_RATES if probe.getCFlagBaud(rate) > 0)


def check_baud_rate(baud_rate: int):
    if isinstance(baud_rate, bool) or not isinstance(baud_rate, int) \
            or baud_rate not in sdk_baud_rates():
        raise PortError(f"baud rate {baud_rate!r} is not one the Dynamixel SDK accepts: "
                        f"{', '.join(map(str, sdk_baud_rates()))}")


def open_port(path: str, baud_rate: int) -> TimedPortHandler:
    """The SDK's PortHandler on `path`, open at `baud_rate` and locked against other users."""
    check_baud_rate(baud_rate)
    port = TimedPortHandler(path, usb_latency_timer_ms(path))
    if not os.path.exists(path):
        raise PortError(f"port {path} does not exist (is the U2D2 plugged in? on Linux it is "
                        "usually /dev/ttyUSB0)")
    try:
        port.setBaudRate(baud_rate)  # opens the port
    except (serial.SerialException, OSError) as exc:
        code = getattr(exc, "errno", None)
        if code == errno.EACCES or "Permission denied" in str(exc):
            raise PortError(f"port {path}: permission denied (on Linux, add yourself to the "
                            "dialout group)") from None
        if code == errno.EBUSY or "busy" in str(exc).lower():
            raise PortError(f"port {path} is busy: another program has it open") from None
        raise PortError(f"port {path} cannot be opened: {exc}") from None
    try:  # two programs on one bus garble each other's packets
        fcntl.flock(port.ser.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        port.closePort()
        raise PortError(f"port {path} is busy: another program has it open (locked)") from None
    return port

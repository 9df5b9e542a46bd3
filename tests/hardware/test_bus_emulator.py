"""The bus emulator, spoken to by the real Dynamixel SDK over a pty: the e-Manual's packets
byte for byte, the instructions, the control table's rules, motion and injected faults."""

import time

import pytest
from dynamixel_sdk import (
    COMM_RX_CORRUPT,
    COMM_RX_TIMEOUT,
    COMM_SUCCESS,
    GroupBulkRead,
    GroupBulkWrite,
    GroupSyncRead,
    PacketHandler,
    PortHandler,
)

from tenaci_opt.core.errors import InvalidInputError
from tenaci_opt.hardware import control_table as table
from tenaci_opt.hardware.emulator.emulated_servo import EmulatedServo
from tenaci_opt.hardware.emulator.emulator import SYNC_WRITE, BusEmulator
from tenaci_opt.hardware.emulator.emulator_process import EmulatorProcess, EmulatorProcessError
from tenaci_opt.hardware.emulator.faults import Fault
from tenaci_opt.hardware.execute.servo_bus import ServoBus
from tenaci_opt.hardware.packets import status_packet
from tenaci_opt.robot.servo_params import FACTORY_P_GAIN, JOINT_P_GAIN, TICK, loop_gain


def _served(emulator):
    with emulator:
        port = PortHandler(emulator.path)
        assert port.openPort()
        yield emulator, port, PacketHandler(2.0)
        port.closePort()


@pytest.fixture
def bus():
    """The emulator in its own process, as timing on a loaded machine needs."""
    yield from _served(EmulatorProcess(ids=(1, 2, 11)))


@pytest.fixture
def bus_in_process():
    """The emulator in this process, for the tests that reach into its servos."""
    yield from _served(BusEmulator(ids=(1, 2, 11)))


def read(packets, port, servo: int, address: int, size: int = 4) -> int:
    """A register's value, asked again should the reply time out (a busy machine can keep the
    emulator's reply past the SDK's packet timeout, ~34 ms); any other failure fails."""
    reader = packets.read1ByteTxRx if size == 1 else packets.read4ByteTxRx
    for _ in range(3):
        value, result, error = reader(port, servo, address)
        if result != COMM_RX_TIMEOUT:
            break
    assert (result, error) == (COMM_SUCCESS, 0)
    return value


def test_one_sync_write_is_the_e_manual_packet_byte_for_byte(bus):
    emulator, port, _ = bus
    # e-Manual, Protocol 2.0, Sync Write example: Goal Position (116) 150 to id 1, 170 to id 2
    ServoBus(port, {}).sync_write("goal_position", {1: 150, 2: 170})
    packets = PacketHandler(2.0)
    packets.ping(port, 1)  # answered after the sync write: the bus is serial
    (received,) = emulator.packets(SYNC_WRITE)
    assert received.packet.raw == bytes.fromhex(
        "FF FF FD 00 FE 11 00 83 74 00 04 00 01 96 00 00 00 02 AA 00 00 00 82 87")
    assert emulator.servos[1].value("goal_position") == 150
    assert emulator.servos[2].value("goal_position") == 170


def test_the_ping_reply_is_the_e_manual_status_packet(bus_in_process):
    emulator, port, packets = bus_in_process
    servo = emulator.servos[1]
    servo.memory[0:2] = (1030).to_bytes(2, "little")  # the e-Manual's example servo
    servo.memory[6] = 0x26
    model, result, error = packets.ping(port, 1)
    assert (model, result, error) == (1030, COMM_SUCCESS, 0)
    # what the SDK read must have been FF FF FD 00 01 07 00 55 00 06 04 26 65 5D; check the
    # emulator's builder gives exactly that
    from tenaci_opt.hardware.packets import status_packet

    assert status_packet(1, 0, bytes([0x06, 0x04, 0x26])) == bytes.fromhex(
        "FF FF FD 00 01 07 00 55 00 06 04 26 65 5D")


def test_a_missing_servo_does_not_answer(bus):
    _, port, packets = bus
    assert packets.ping(port, 12)[1] == COMM_RX_TIMEOUT


def test_byte_stuffing_both_ways(bus):
    emulator, port, packets = bus
    value = 0x00FDFFFF  # FF FF FD 00 in the data
    assert packets.write4ByteTxRx(port, 1, 116, value) == (COMM_SUCCESS, 0)
    assert emulator.servos[1].value("goal_position") == value
    # the reply carries it stuffed (FF FF FD FD) and the SDK unstuffs it
    assert packets.read4ByteTxRx(port, 1, 116) == (value, COMM_SUCCESS, 0)
    from tenaci_opt.hardware.packets import PacketReader, status_packet

    reply = status_packet(1, 0, value.to_bytes(4, "little"))
    assert b"\xff\xff\xfd\xfd" in reply and reply[5] == 4 + 4 + 1  # one stuffed byte
    # a stuffed instruction is unstuffed on the way in (the SDK 4.1 python drops the stuffing
    # it computes, so the emulator is also fed a stuffed packet by hand)
    reader = PacketReader()
    reader.feed(bytes([0xFF, 0xFF, 0xFD, 0x00, 0x01]) + reply[5:7] + bytes([0x03])
                + reply[8:-2] + b"\x00\x00")
    stuffed = bytearray(reader.buffer)
    from tenaci_opt.hardware.packets import crc16

    crc = crc16(bytes(stuffed[:-2]))
    stuffed[-2:] = bytes([crc & 0xFF, crc >> 8])
    reader = PacketReader()
    reader.feed(bytes(stuffed))
    packet = reader.next()
    assert packet.crc_ok and packet.params == bytes([0x00]) + value.to_bytes(4, "little")


def test_eeprom_only_with_torque_off_and_read_only_items_refused(bus):
    _, port, packets = bus
    assert packets.write1ByteTxRx(port, 1, 11, 4) == (COMM_SUCCESS, 0)  # torque off: fine
    assert packets.write1ByteTxRx(port, 1, 64, 1) == (COMM_SUCCESS, 0)
    assert packets.write1ByteTxRx(port, 1, 11, 3) == (COMM_SUCCESS, 7)  # access error
    assert packets.read1ByteTxRx(port, 1, 11)[0] == 4
    assert packets.write4ByteTxRx(port, 1, 132, 5)[1] == 7  # Present Position is read-only


def test_a_new_operating_mode_resets_the_profile_registers(bus):
    emulator, port, packets = bus
    packets.write4ByteTxRx(port, 1, 112, 300)
    packets.write4ByteTxRx(port, 1, 108, 100)
    packets.write1ByteTxRx(port, 1, 11, 5)
    assert read(packets, port, 1, 112) == 0
    assert read(packets, port, 1, 108) == 0


def test_a_time_based_profile_moves_the_servo_in_its_span(bus):
    emulator, port, packets = bus
    for address, size, value in ((10, 1, 4), (112, 4, 300), (108, 4, 100), (64, 1, 1)):
        writer = packets.write1ByteTxRx if size == 1 else packets.write4ByteTxRx
        assert writer(port, 1, address, value) == (COMM_SUCCESS, 0)
    start = time.monotonic()
    packets.write4ByteTxRx(port, 1, 116, 2048 + 400)
    time.sleep(0.1)
    mid = read(packets, port, 1, 132)
    assert read(packets, port, 1, 122, size=1) == 1  # Moving during the profile
    assert 2048 < mid < 2448
    while time.monotonic() - start < 0.6:
        time.sleep(0.02)
    position = read(packets, port, 1, 132)
    assert abs(position - 2448) <= 8
    assert read(packets, port, 1, 122, size=1) == 0


def test_sync_read_bulk_read_and_bulk_write(bus):
    emulator, port, packets = bus
    writer = GroupBulkWrite(port, packets)
    assert writer.addParam(1, 65, 1, [1])  # LED
    assert writer.addParam(2, 84, 2, [0x20, 0x03])  # Position P Gain 800
    assert writer.txPacket() == COMM_SUCCESS
    reader = GroupBulkRead(port, packets)  # answered after the write: the bus is serial
    reader.addParam(1, 65, 1)
    reader.addParam(2, 84, 2)
    assert reader.txRxPacket() == COMM_SUCCESS
    assert reader.getData(1, 65, 1) == 1 and reader.getData(2, 84, 2) == 800
    assert emulator.servos[1].value("led") == 1
    sync = GroupSyncRead(port, packets, 0, 2)  # Model Number
    sync.addParam(1)
    sync.addParam(11)
    assert sync.txRxPacket() == COMM_SUCCESS
    assert sync.getData(11, 0, 2) == table.XM430_W350


def test_broadcast_ping_answers_in_id_order(bus):
    _, port, packets = bus
    ids, result = packets.broadcastPing(port)
    assert result == COMM_SUCCESS and sorted(ids) == [1, 2, 11]


def test_reboot_clears_a_hardware_error(bus_in_process):
    emulator, port, packets = bus_in_process
    packets.write1ByteTxRx(port, 1, 64, 1)
    emulator.servos[1].raise_hardware_error(emulator.now(), 0x20)
    value, result, error = packets.read1ByteTxRx(port, 1, 70)
    assert (value, result) == (0x20, COMM_SUCCESS) and error & 0x80  # the alert bit
    assert packets.read1ByteTxRx(port, 1, 64)[0] == 0  # shut down: torque off
    assert packets.write1ByteTxRx(port, 1, 64, 1)[1] == 0x80 | 7  # and stays off (alert)
    assert packets.reboot(port, 1) == (COMM_SUCCESS, 0)
    assert packets.read1ByteTxRx(port, 1, 70) == (0, COMM_SUCCESS, 0)


def test_injected_reply_faults():
    faults = (Fault("crc", 1, 0.0, 1), Fault("drop", 2, 0.0, 1), Fault("vanish", 11, 0.0))
    with EmulatorProcess(ids=(1, 2, 11), faults=faults) as emulator:
        port = PortHandler(emulator.path)
        port.openPort()
        packets = PacketHandler(2.0)
        packets.write1ByteTxRx(port, 1, 64, 1)
        packets.write4ByteTxRx(port, 1, 116, 2048)  # the motion starts: faults at t = 0
        time.sleep(0.1)  # the emulator injects them on its next idle tick
        assert packets.read1ByteTxRx(port, 1, 7)[1] == COMM_RX_CORRUPT
        assert packets.read1ByteTxRx(port, 1, 7)[:2] == (1, COMM_SUCCESS)  # one reply only
        assert packets.read1ByteTxRx(port, 2, 7)[1] == COMM_RX_TIMEOUT
        assert packets.read1ByteTxRx(port, 2, 7)[:2] == (2, COMM_SUCCESS)
        assert packets.ping(port, 11)[1] == COMM_RX_TIMEOUT  # gone for good
        assert packets.ping(port, 11)[1] == COMM_RX_TIMEOUT
        port.closePort()


def test_the_emulator_process_is_asked_only_while_it_runs():
    emulator = EmulatorProcess(ids=(1,), start_ticks={1: 1000})
    with emulator:
        assert emulator.present_ticks(1) == 1000 and not emulator.servos[1].torque_on
        assert emulator.now() > 0
    with pytest.raises(EmulatorProcessError, match="not running .*present_ticks"):
        emulator.present_ticks(1)


@pytest.mark.parametrize("text, fault", [
    ("overload:12@2.5", Fault("overload", 12, 2.5)),
    ("drop:13@1x3", Fault("drop", 13, 1.0, 3)), ("late:12@0.5x2", Fault("late", 12, 0.5, 2)),
    ("electrical-shock:11@0", Fault("electrical-shock", 11, 0.0)),
])
def test_fault_syntax(text, fault):
    assert Fault.parse(text) == fault


@pytest.mark.parametrize("text, allowed", [
    ("overload", "KIND:ID@SECONDS"), ("melt:12@1", "allowed drop, crc"),
    ("drop:12@-1", "KIND:ID@SECONDS"), ("drop:12@1x0", "1 or more")])
def test_bad_fault_syntax_says_what_is_allowed(text, allowed):
    with pytest.raises(InvalidInputError, match=allowed):
        Fault.parse(text)


def test_a_velocity_based_profile_runs_at_its_profile_velocity(bus):
    emulator, port, packets = bus
    # Drive Mode 0: Profile Velocity 100 x 0.229 rpm = 2.40 rad/s, no acceleration ramp
    for address, size, value in ((10, 1, 0), (112, 4, 100), (108, 4, 0), (64, 1, 1)):
        writer = packets.write1ByteTxRx if size == 1 else packets.write4ByteTxRx
        assert writer(port, 1, address, value) == (COMM_SUCCESS, 0)
    packets.write4ByteTxRx(port, 1, 116, 2048 + 400)  # 0.614 rad: 0.256 s at 2.40 rad/s
    time.sleep(0.12)
    velocity = read(packets, port, 1, 128) * 0.229 * 2 * 3.14159 / 60
    assert velocity == pytest.approx(2.40, rel=0.1)
    time.sleep(0.5)
    assert abs(read(packets, port, 1, 132) - 2448) <= 8


class _QuietPort:
    """A port whose line holds nothing between the fake packet handler's replies."""

    def setPacketTimeoutMillis(self, msec):  # noqa: N802 (the SDK's name)
        pass

    def clearPort(self):  # noqa: N802 (the SDK's name)
        pass

    def getBytesAvailable(self):  # noqa: N802 (the SDK's name)
        return 0


class _FlakyPackets:
    """A packet handler whose first `failures` Hardware Error Status reads get no reply, and
    whose line then holds `stale` late state replies of the same servo before the answer."""

    def __init__(self, failures, stale=0):
        self.failures, self.stale, self.failing = failures, stale, False

    def readTx(self, port, servo_id, address, length):  # noqa: N802 (the SDK's name)
        self.failing, self.failures = self.failures > 0, max(self.failures - 1, 0)
        return COMM_SUCCESS

    def rxPacket(self, port, fast_option):  # noqa: N802 (the SDK's name)
        if self.failing:
            return [], COMM_RX_TIMEOUT
        if self.stale:
            self.stale -= 1
            return status_packet(12, 0x80, bytes(14)), COMM_SUCCESS
        return status_packet(12, 0x80, bytes([0x20])), COMM_SUCCESS

    def getTxRxResult(self, result):  # noqa: N802 (the SDK's name)
        return "no status packet"


@pytest.mark.parametrize("failures, stale, named", [(2, 0, "overload"),
                                                    (4, 0, "could not be read"),
                                                    (0, 2, "overload")])
def test_the_hardware_error_is_read_with_retries(failures, stale, named):
    """Retried on failures; a late reply of another length (a state read's) passed over."""
    from tenaci_opt.hardware.execute.errors import HardwareError

    bus = ServoBus(_QuietPort(), {12: "joint 2"}, retries=3)
    bus.packets = _FlakyPackets(failures, stale)
    with pytest.raises(HardwareError, match=rf"servo 12 \(joint 2\) reports a hardware error: "
                                            rf".*{named}"):
        bus.raise_hardware_error(12)



def test_the_loop_runs_at_the_p_gain_the_servo_holds():
    """Two servos on one profile, one at the factory's P gain and one at the executor's,
    trail it by each loop's lag, speed / gain: the emulated loop takes its gain from its
    control table."""
    servos = [EmulatedServo(1, 0.0), EmulatedServo(2, 0.0)]
    assert servos[0].value("position_p_gain") == FACTORY_P_GAIN  # as powered on
    assert servos[1].write(0.0, 84, JOINT_P_GAIN.to_bytes(2, "little")) == 0
    for servo in servos:
        for address, size, value in ((10, 1, 4), (112, 4, 600), (108, 4, 100), (64, 1, 1),
                                     (116, 4, 2048 + 600)):
            assert servo.write(0.0, address, value.to_bytes(size, "little")) == 0
        servo.refresh(0.3)  # mid-profile, at its top speed
    for servo, p_gain in zip(servos, (FACTORY_P_GAIN, JOINT_P_GAIN), strict=True):
        speed = servo.value("present_velocity") * table.RAD_S_PER_VELOCITY_UNIT
        lag = (servo.value("position_trajectory") - servo.value("present_position")) * TICK
        assert lag == pytest.approx(speed / loop_gain(p_gain), rel=0.1)

import math

import numpy as np
import pytest

from tenaci_opt.core.errors import InvalidInputError
from tenaci_opt.robot.gripper import REFERENCE_TICKS, Gripper
from tenaci_opt.robot.servo_map import ServoMap


def test_ticks_round_trip_with_calibration_offsets():
    servos = ServoMap(offsets=(0.01, -0.06, 0.0, 0.03))
    q = np.array([[0.0, 0.5, -1.0, 1.5], [-2.0, 1.0, 0.2, -0.3]])
    ticks = servos.to_ticks(q)
    assert ticks.dtype.kind == "i"
    np.testing.assert_allclose(servos.from_ticks(ticks), q, atol=2 * math.pi / 4096)


def test_zero_angle_is_tick_2048_and_direction_is_counter_clockwise():
    servos = ServoMap()
    np.testing.assert_array_equal(servos.to_ticks(np.zeros(4)), [2048] * 4)
    assert servos.to_ticks([math.pi / 2, 0, 0, 0])[0] == 3072
    assert ServoMap(offsets=(0.1, 0, 0, 0)).to_ticks(np.zeros(4))[0] == round(
        2048 + 0.1 * 4096 / (2 * math.pi)
    )


def test_angles_outside_one_turn_are_refused():
    with pytest.raises(InvalidInputError, match="0..4095"):
        ServoMap().to_ticks([3.2, 0, 0, 0])


def test_gripper_states_map_back_to_the_reference_ticks():
    gripper = Gripper()
    for name, ticks in REFERENCE_TICKS.items():
        assert abs(gripper.ticks(name) - ticks) <= 1
    assert gripper.opening("open") > gripper.opening("hold_pen") > gripper.opening("hold_cube")
    # Holding a 25 mm cube squeezes it: the jaw gap is just under 25 mm.
    assert 0.020 < Gripper.jaw_gap(gripper.opening("hold_cube")) < 0.025


def test_gripper_rejects_unknown_states_and_out_of_range_openings():
    with pytest.raises(InvalidInputError, match="allowed: \\['closed', 'hold_cube'"):
        Gripper().opening("ajar")
    with pytest.raises(InvalidInputError, match="outside -0.01..0.019"):
        Gripper().opening(0.05)

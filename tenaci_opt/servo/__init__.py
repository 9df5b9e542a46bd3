"""The servos as they move: the XM430-W350 model (time-based profile, position loop, motor,
bus delay, gravity, backlash), the gripper's motion, loads, the parameter band, calibration,
the executor's command stream and tracking."""

from ..robot.servo_params import ServoParams
from .band import BAND_SAMPLES, Band, band_params
from .calibrate import CalibrationFit, ServoLog, fit_servo_model
from .compensation import compensated, sag
from .coursework_stream import CourseworkStream, coursework_stream
from .gripper_motion import GripperMove, GripperResponse, simulate_gripper
from .loads import LoadTimeline, joint_loads, plan_loads
from .model import CommandStream, ServoDynamics, ServoResponse, simulate
from .profile import Profile, ProfileRegisters
from .streaming import (
    REFERENCE_REGISTERS,
    StreamedPlan,
    StreamError,
    StreamSettings,
    reference_stream,
    stream_plan,
)
from .tracking import DrawingAccuracy, StopAccuracy, drawing_accuracy, stop_accuracy

__all__ = [
    "Band",
    "band_params",
    "BAND_SAMPLES",
    "CalibrationFit",
    "CommandStream",
    "compensated",
    "coursework_stream",
    "CourseworkStream",
    "drawing_accuracy",
    "DrawingAccuracy",
    "fit_servo_model",
    "GripperMove",
    "GripperResponse",
    "joint_loads",
    "LoadTimeline",
    "plan_loads",
    "Profile",
    "ProfileRegisters",
    "REFERENCE_REGISTERS",
    "reference_stream",
    "sag",
    "ServoDynamics",
    "ServoLog",
    "ServoParams",
    "ServoResponse",
    "simulate",
    "simulate_gripper",
    "stop_accuracy",
    "StopAccuracy",
    "stream_plan",
    "StreamedPlan",
    "StreamError",
    "StreamSettings",
]

"""The reference planner's numbers (docs/baseline.md), in one place.

Values marked "assumed" are not in docs/baseline.md (the reference tuned them on the robot and did
not publish them); they are the project's choice, and configuration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

DOWN = -math.pi / 2
STRAIGHT = 0.0


@dataclass(frozen=True)
class Approach:
    """TCP heights (m) for one gripper orientation over a cube in a standard holder."""

    pitch: float
    grip_z: float
    safe_z: float


FACING_DOWN = Approach(DOWN, 0.037, 0.070)
FACING_STRAIGHT = Approach(STRAIGHT, 0.029, 0.080)


@dataclass(frozen=True)
class BaselineParams:
    period: float = 0.05
    pick_down_offset: float = 0.018  # radial offset when a cube gripped from above is placed
    place_down_offset: float = 0.007  # ... and when a cube gripped straight is placed down
    side_approach_offset: float = 0.025
    side_approach_rise: float = 0.04
    side_approach_pitch: float = -0.15
    search_step: float = 0.01
    search_limit: float = 0.5
    stack_rise: float = 0.024  # grip height facing straight minus the 5 mm holder floor
    holder_floor: float = 0.005
    avoidance_bounce: bool = True
    avoidance_distance: float = 0.15
    avoidance_lift: float = math.pi / 6
    avoidance_time: float = 0.75
    rotation_lift_down_to_straight: float = math.pi / 6
    rotation_lift_straight_to_down: float = math.pi / 3
    # drawing (task 3)
    pen_z: float = 0.078
    pen_lift: float = 0.05
    arc_step: float = 0.1  # rad between arc waypoints
    arc_time: float = 2.0
    line_time: float = 1.0  # assumed: the reference's drawing took about 11 s in all
    pen_move_time: float = 0.5  # assumed: moves between strokes and to the sheet
    pen_updown_time: float = 0.3  # assumed


# Times of the building blocks (s), as docs/baseline.md lists them.
MOVE_TIMES = {"above_start": 0.3, "grip": 0.12, "lift": 0.12, "above_finish": 0.2,
              "place": 0.12, "retreat": 0.12}
PICK_DOWN_PLACE_STRAIGHT_TIMES = {"above_start": 0.6, "grip": 0.12, "lift": 0.12,
                                  "bounce": 0.5, "above_finish": 0.62, "place": 0.2,
                                  "retreat": 0.12}
PICK_STRAIGHT_PLACE_DOWN_TIMES = {"above_start": 0.8, "grip": 0.2, "lift": 0.12,
                                  "bounce": 0.5, "above_finish": 0.62, "place": 0.2,
                                  "retreat": 0.12}

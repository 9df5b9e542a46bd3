"""What the servos do with a stream of goals: the joint trajectory they follow.

Each goal takes effect one bus delay after it is written and re-plans the time-based profile
(`profile`); a P-only position loop drives the motor towards the profile's output; the motor's
velocity follows with a time constant, within its speed and acceleration (torque) limits
(`params`). Vectorised over joints; integrated with a fixed step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core.errors import InvalidInputError
from ..core.validation import finite_array, require_increasing
from ..robot.servo_params import JOINT_P_GAIN, TICK, ServoParams
from .profile import Profile, ProfileRegisters

# N m: a joint loaded less than this floats inside its gears' play (the gearbox's friction,
# assumed)
LASH_TORQUE = 0.02


@dataclass(frozen=True)
class CommandStream:
    """Goal positions written at times t (n,), one row per write (n, joints), with the
    profile registers they were written under."""

    t: np.ndarray
    goals: np.ndarray
    registers: ProfileRegisters
    # s after t at which each joint's goal leaves the host, when the joints are written one
    # write at a time (as the coursework did); None: all in one SyncWrite at t
    joint_offsets: np.ndarray | None = None

    def __post_init__(self):
        t = finite_array(self.t, "command times")
        goals = finite_array(self.goals, "command goals")
        if t.ndim != 1 or goals.ndim != 2 or goals.shape[0] != t.size or t.size == 0:
            raise InvalidInputError(
                f"a command stream needs times (n,) and goals (n, joints); got {t.shape} and "
                f"{goals.shape}")
        require_increasing(t, "command times")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "goals", goals)
        if self.joint_offsets is not None:
            offsets = finite_array(self.joint_offsets, "command joint offsets")
            if offsets.shape != (goals.shape[1],) or np.any(offsets < 0):
                raise InvalidInputError(f"joint offsets must be {goals.shape[1]} times >= 0 "
                                        f"s, got {offsets.tolist()}")
            object.__setattr__(self, "joint_offsets", offsets)

    @property
    def period(self) -> float:
        return float(np.median(np.diff(self.t))) if self.t.size > 1 else 0.0


@dataclass(frozen=True)
class ServoResponse:
    """The simulated joints at times t (m,): positions q, velocities v, and the profile's
    output (the reference the position loop tracks), all (m, joints)."""

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    reference: np.ndarray

    def at(self, times) -> np.ndarray:
        """q at the given times (linear between steps)."""
        times = np.asarray(times, float)
        return np.column_stack([np.interp(times, self.t, self.q[:, j])
                                for j in range(self.q.shape[1])])


class ServoDynamics:
    """The loop and motor of some joints, stepped forward in time: what `simulate` integrates
    over a whole stream, and what the bus emulator advances as real time passes.

    A goal re-plans the profile at its arrival time (`retarget`); `advance(t)` integrates in
    fixed steps up to t. `hold` (torque off, or a stalled joint) stops the motor where it is.
    The motor turns the joint through the gears' backlash: a joint under a load rests against
    the load's side of the play, an unloaded one stays where it is inside it. `x` is the joint,
    as the encoder on the output shaft sees it; `load` the torque on it (N m).
    """

    def __init__(self, t0: float, q0, registers: ProfileRegisters,
                 params: ServoParams | None = None, load=None):
        self.params = params or ServoParams()
        self.t = float(t0)
        self.x = np.array(q0, float)
        n = self.x.size
        p = self.params
        self.v = np.zeros_like(self.x)
        self.profile = Profile.at_rest(self.t, self.x, registers)
        self.held = np.zeros(self.x.shape, bool)
        self.load = np.zeros(n) if load is None else np.array(load, float)
        share = p.voltage_share
        self._gain = p.joint_values("position_gain", n)
        self._speed = p.joint_values("max_velocity", n) * share
        self._stall = p.joint_values("stall_torque", n) * share
        self._tau = p.joint_values("velocity_time_constant", n)
        self._dv = p.joint_values("max_acceleration", n) * p.step
        self._play = p.joint_values("backlash", n) / 2
        self.motor = self.x - self._lash_side() * self._play
        # rad each joint cannot pass going up: what the gripper closes on (inf: nothing)
        self.stop_above = np.full(n, np.inf)
        self._drive = np.zeros(n)

    def set_p_gain(self, p_gain: float):
        """Run the loop at Position P Gain `p_gain`: the parameters' gain is the one at the P
        gain the executor writes, and the loop's gain is in proportion to P."""
        self._gain = self.params.joint_values("position_gain", self.x.size) * (
            p_gain / JOINT_P_GAIN)

    def retarget(self, t: float, goal, registers: ProfileRegisters, joints=None):
        self.profile = self.profile.retarget(t, np.asarray(goal, float), registers, joints)

    def hold(self, joints, held: bool = True):
        """Stop (or release) the motor of these joints; a held joint keeps its position."""
        self.held[joints] = held
        if held:
            self.v[joints] = 0.0

    def reference(self) -> np.ndarray:
        return self.profile.state(self.t)[0]

    def sensed(self) -> np.ndarray:
        """The joint as the servo reads it: in whole encoder ticks, unless not quantised."""
        return np.round(self.x / TICK) * TICK if self.params.quantise else self.x

    def torque(self) -> np.ndarray:
        """N m the motors put out: their duty's share of the stall torque, less what their
        speed takes (the torque-speed line), as the servo's current reads it."""
        return self._stall * (self._drive - self.v) / self._speed

    def _lash_side(self) -> np.ndarray:
        return np.sign(self.load) * (np.abs(self.load) > LASH_TORQUE)

    def step(self) -> np.ndarray:
        """One integration step; returns the profile's output at the new time's start.

        The loop's duty (gain x error / no-load speed, within 100 %) sets the motor's speed
        on its torque-speed line, which the load shifts by speed x load / stall torque."""
        reference, _ = self.profile.state(self.t)
        if self.x.size == 1:
            self._step_one(float(reference[0]))
        else:
            self._step_all(reference)
        self.t += self.params.step
        return reference

    def _step_all(self, reference: np.ndarray):
        p = self.params
        drive = np.clip(self._gain * (reference - self.sensed()), -self._speed, self._speed)
        command = np.clip(drive + self._speed * self.load / self._stall, -self._speed,
                          self._speed)
        self.v = self.v + np.clip((command - self.v) * (p.step / self._tau), -self._dv,
                                  self._dv)
        self.v[self.held] = 0.0
        self.motor = self.motor + self.v * p.step
        side = self._lash_side()
        loose = np.clip(self.x, self.motor - self._play, self.motor + self._play)
        moved = np.where(side != 0, self.motor + side * self._play, loose)
        # a held joint stays: its gears settle behind it instead
        self.motor = np.where(self.held, self.x - side * self._play, self.motor)
        self.x = np.where(self.held, self.x, moved)
        self._drive = drive
        blocked = self.x > self.stop_above
        if blocked.any():  # against an object: the joint stands there and the motor pushes
            self.x = np.minimum(self.x, self.stop_above)
            self.motor = np.minimum(self.motor, self.stop_above + self._play)
            self.v = np.where(blocked, np.minimum(self.v, 0.0), self.v)

    def _step_one(self, reference: float):
        """The same for one joint (a servo of the emulator) in floats: a few microseconds,
        where the arrays' overhead takes tens."""
        p = self.params
        speed, play, dv = float(self._speed[0]), float(self._play[0]), float(self._dv[0])
        x, v, motor, load = float(self.x[0]), float(self.v[0]), float(self.motor[0]), \
            float(self.load[0])
        sensed = round(x / TICK) * TICK if p.quantise else x
        drive = min(max(float(self._gain[0]) * (reference - sensed), -speed), speed)
        command = min(max(drive + speed * load / float(self._stall[0]), -speed), speed)
        v += min(max((command - v) * (p.step / float(self._tau[0])), -dv), dv)
        side = math.copysign(1.0, load) if abs(load) > LASH_TORQUE else 0.0
        if self.held[0]:  # a held joint stays: its gears settle behind it instead
            v, motor = 0.0, x - side * play
        else:
            motor += v * p.step
            x = motor + side * play if side else min(max(x, motor - play), motor + play)
        stop = float(self.stop_above[0])
        if x > stop:  # against an object: the joint stands there and the motor pushes
            x, motor, v = stop, min(motor, stop + play), min(v, 0.0)
        self.x[0], self.v[0], self.motor[0], self._drive[0] = x, v, motor, drive

    def advance(self, t: float):
        """Integrate up to time t (to the last whole step before it)."""
        while self.t + self.params.step <= t + 1e-12:
            self.step()


def _arrivals(stream: CommandStream, params: ServoParams):
    """(time, goal row, joints mask or None) of every goal's arrival, in time order."""
    n_joints = stream.goals.shape[1]
    if stream.joint_offsets is None:
        return [(t, k, None) for k, t in enumerate(stream.t + params.bus_delay(n_joints))]
    events = []
    for j, offset in enumerate(stream.joint_offsets):
        mask = np.arange(n_joints) == j
        events += [(t, k, mask) for k, t in enumerate(stream.t + offset + params.write_delay())]
    return sorted(events, key=lambda e: (e[0], e[1]))


def simulate(stream: CommandStream, params: ServoParams | None = None, q0=None,
             settle: float = 0.3, loads=None) -> ServoResponse:
    """The joints' response to `stream`, from rest at q0 (default: the first goal), until
    `settle` s after the last goal was written, under `loads` (a `loads.LoadTimeline`; none
    by default)."""
    params = params or ServoParams()
    n_joints = stream.goals.shape[1]
    x0 = np.array(stream.goals[0] if q0 is None else q0, float)
    if x0.shape != (n_joints,):
        raise InvalidInputError(f"q0 must have {n_joints} joints, got shape {x0.shape}")
    goals = np.round(stream.goals / TICK) * TICK if params.quantise else stream.goals
    dt = params.step
    arrivals = _arrivals(stream, params)
    times = np.arange(stream.t[0], stream.t[-1] + settle + dt / 2, dt)
    load = None if loads is None else loads.at(times)
    if load is not None and load.shape[1] != n_joints:
        raise InvalidInputError(f"the loads are for {load.shape[1]} joints, the stream has "
                                f"{n_joints}")
    dynamics = ServoDynamics(times[0], x0, stream.registers, params,
                             None if load is None else load[0])
    q_out = np.empty((times.size, n_joints))
    v_out = np.empty_like(q_out)
    ref_out = np.empty_like(q_out)
    next_event = 0
    for i, t in enumerate(times):
        while next_event < len(arrivals) and arrivals[next_event][0] <= t + 1e-12:
            at, k, joints = arrivals[next_event]
            # from the goal's own arrival time, so the response moves smoothly with the delay
            dynamics.retarget(at, goals[k], stream.registers, joints)
            next_event += 1
        if load is not None:
            dynamics.load = load[i]
        dynamics.t = t  # the fixed grid, free of accumulated rounding
        ref_out[i] = dynamics.step()
        q_out[i], v_out[i] = dynamics.x, dynamics.v
    return ServoResponse(times, q_out, v_out, ref_out)

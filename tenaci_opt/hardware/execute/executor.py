"""Running a verified plan on the arm: the servos checked and configured, the command stream
sent one Sync Write per cycle on a monotonic schedule, the servos read back, the gripper
commanded between stages, every cycle logged; any fault ends in a braking stop that holds
position with torque on.

Order of work (nothing moves before the last of the checks):
1. the plan's verification, limits and calibration (`preflight`), the stream and its ticks;
2. the port; each servo pinged and its model checked, no hardware error standing, the arm at
   the plan's start (or, when asked, a slow approach first);
3. Drive Mode (time-based profile) and Operating Mode, written with torque off only where they
   differ (torque off lets the arm sag), the profile registers, torque on;
4. the stream; then a settle, a final read and the summary.
"""

from __future__ import annotations

import gc
import logging
import signal
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...plans.plan import Plan
from ...plans.trajectory import GripperCommand
from ...robot.arm import Arm
from ...robot.servo_map import CENTER_TICK
from ...robot.servo_params import JOINT_P_GAIN
from ...servo import ServoParams
from ...servo.compensation import plan_compensated, sag
from ...servo.loads import joint_loads
from ...servo.streaming import (
    StreamedPlan,
    StreamSettings,
    approach_stream,
    braking_stream,
    stream_plan,
)
from .bring_up import check_servos, configure_servos
from .budget import CycleBudget
from .errors import (
    ArmRefused,
    CommunicationError,
    ExecutionError,
    ExecutionFault,
    HardwareError,
    RunStopped,
)
from .gripper_driver import GripperDriver
from .port import open_port
from .preflight import check_plan
from .recent_goals import RecentGoals
from .run_log import RunLogWriter
from .servo_bus import BusState, ServoBus
from .settings import ExecutorSettings
from .summary import RunStats, RunSummary


@dataclass
class _Segment:
    """One streamed phase: its goals (where the joints are meant to be), the goals written
    for them (compensated, or the same), and the gripper commands by cycle index."""

    name: str
    stream: StreamedPlan
    gripper: dict[int, GripperCommand] = field(default_factory=dict)  # by cycle
    written: np.ndarray | None = None

    def goal_written(self, k: int) -> np.ndarray:
        return self.stream.command.goals[k] if self.written is None else self.written[k]


log = logging.getLogger(__name__)
STILL_RAD = 1e-7  # goals closer than this from one cycle to the next are a hold


class Executor:
    def __init__(self, arm: Arm, settings: ExecutorSettings, log_path: str | Path,
                 servo_params: ServoParams | None = None):
        self.arm, self.settings = arm, settings
        self.params = servo_params or ServoParams(baud_rate=settings.baud_rate)
        self.log_path = Path(log_path)
        self.joint_ids = tuple(arm.servos.joint_ids)
        self.gripper_id = arm.gripper.servo_id
        self.ids = (*self.joint_ids, self.gripper_id)
        self.names = {i: f"joint {k + 1}" for k, i in enumerate(self.joint_ids)}
        self.names[self.gripper_id] = "gripper"
        self.stream_settings = StreamSettings.for_servos(self.params, period=settings.period)
        self.budget = CycleBudget.of(settings.period, settings.baud_rate,
                                     read_every=settings.read_every)

    # -- the whole run -------------------------------------------------------------------

    def run(self, plan: Plan, source: str = "the plan") -> RunSummary:
        s = self.settings
        check_plan(plan, self.arm, s.allow_unverified, s.allow_other_robot, source, s.period)
        streamed = stream_plan(plan, self.arm.limits, self.stream_settings)
        self.arm.servos.to_ticks(streamed.command.goals)  # every goal within the servos' range
        for command in streamed.gripper:
            self.arm.gripper.ticks(command.opening)
        port = open_port(s.port, s.baud_rate)
        try:
            self._start(port)
            if port.latency_timer_ms > 4:
                self.events.append(f"the adapter's USB latency timer is "
                                   f"{port.latency_timer_ms:g} ms: set it to 1 ms (ROBOTIS's "
                                   "advice) or replies may come too late for the period")
            return self._run(plan, streamed, source)
        finally:
            port.closePort()

    def _start(self, port):
        self.events: list[str] = []
        self.retry_count = 0
        self.log = None
        self.bus = ServoBus(port, self.names, self.settings.retries, on_retry=self._retried)
        check_servos(self.bus, self.ids, f"{self.settings.baud_rate} Bd on {self.settings.port}")

    def _retried(self, servo_id, what: str):
        self.retry_count += 1
        if self.log is not None:
            self.log.event(self._now(), "retry", servo=servo_id, what=what)

    def _run(self, plan: Plan, streamed: StreamedPlan, source: str) -> RunSummary:
        s = self.settings
        state = self.bus.read_state(self.ids)
        q_present = self.arm.servos.from_ticks(state.ticks[:4])
        q_start = streamed.command.goals[0]
        segments = []
        off = np.abs(q_present - q_start)
        if np.any(off > s.start_tolerance):
            if not s.move_to_start:
                j = int(np.argmax(off))
                raise ArmRefused(
                    f"the arm is not at the plan's start: joint {j + 1} is at "
                    f"{q_present[j]:.3f} rad, the plan starts at {q_start[j]:.3f} rad (off by "
                    f"{off[j]:.3f} > {s.start_tolerance} rad); pass --move-to-start to go "
                    "there slowly first; nothing was moved")
            segments.append(_Segment("approach", approach_stream(
                self.arm.limits, q_present, q_start, s.approach_speed, s.period,
                self.stream_settings.registers)))
        gripper_at = {}
        for command in streamed.gripper:
            k = int(np.searchsorted(streamed.command.t, command.t - 1e-9))
            gripper_at[min(k, len(streamed.command.t) - 1)] = command
        segments.append(_Segment("plan", streamed, gripper_at, self._compensated(plan, streamed)))

        self.log = RunLogWriter(self.log_path)
        self.t0 = time.monotonic()
        self.gripper = GripperDriver(self.bus, self.arm.gripper, self.gripper_id, s,
                                     self._event, self._now)
        self.log.header(plan=source, port=s.port, baud=s.baud_rate, period=s.period,
                        registers=[self.stream_settings.registers.span_ms,
                                   self.stream_settings.registers.acceleration_ms],
                        lead_s=self.stream_settings.lead_time, joint_ids=list(self.joint_ids),
                        gripper_id=self.gripper_id, offsets=list(self.arm.servos.offsets),
                        p_gain=JOINT_P_GAIN,
                        dry_run=s.dry_run, read_every=self.budget.read_every,
                        started=time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                        present=q_present.round(6).tolist())
        self._stats = RunStats()
        self._expected = RecentGoals(self._now(), q_present, self.stream_settings.lead_time)
        self._last = (q_present, np.zeros(4), np.zeros(4))  # commanded state, for braking
        fault = None
        restore = self._catch_signals()
        # No garbage collection while the arm moves: a full pass over a process that planned
        # (CasADi graphs) stalls the loop for tens of milliseconds. Reference counting still
        # frees the loop's own objects; the collector runs again once the arm holds.
        gc.collect()
        collecting = gc.isenabled()
        gc.disable()
        try:
            self._configure()
            self._gripper_to(plan.waypoints[0].gripper if plan.waypoints else None)
            for segment in segments:
                self._stream(segment)
            self._settle()
        except RunStopped as stop:
            fault = stop
        except (CommunicationError, HardwareError) as exc:  # during setup: nothing moves yet
            kind = "hardware" if isinstance(exc, HardwareError) else "communication"
            fault = RunStopped(kind, str(exc), exc.servo_id)
        finally:
            restore()
        try:
            if fault is not None:
                self._safe_stop(fault)
        finally:
            if collecting:
                gc.enable()
        final = self._final_error(streamed) if fault is None else None
        summary = self._summary(fault, final)
        self.log.close({k: v for k, v in summary.__dict__.items() if k != "log_path"}
                       | {"log_path": str(summary.log_path)})
        if fault is not None:
            raise ExecutionFault(fault.kind, f"{fault.message}; the arm was stopped and holds "
                                             f"position (torque on); log: {self.log_path}")
        return summary

    def _compensated(self, plan: Plan, streamed: StreamedPlan) -> np.ndarray | None:
        """The plan's goals moved against the modelled sag and backlash (`servo.compensation`)."""
        if not self.settings.compensate:
            return None
        return plan_compensated(self.arm, plan, streamed.command, streamed.stream_time,
                                streamed.arrival_lag, self.params).goals

    # -- setup ---------------------------------------------------------------------------

    def _now(self) -> float:
        return time.monotonic() - self.t0

    def _event(self, event: str, text: str, sync: bool = False, **fields):
        log.info("%s: %s", event, text)
        self.events.append(text)
        self.log.event(self._now(), event, sync=sync, text=text, **fields)

    def _configure(self):
        """Time-based profile, position modes, profile registers, torque on."""
        if self.settings.dry_run:
            self._event("dry_run", "dry run: no configuration, torque or goal writes")
            return
        registers = self.stream_settings.registers
        configure_servos(self.bus, self.joint_ids, self.gripper_id, registers,
                         self.settings.gripper_registers, self._event)
        self._event("configured", f"time-based profile {registers.span_ms}/"
                                  f"{registers.acceleration_ms} ms, torque on")

    # -- the gripper ---------------------------------------------------------------------

    def _gripper_to(self, opening: float | None):
        """Before the motion: the gripper to the plan's first opening, waited for."""
        if opening is None:
            return
        self.gripper.command(opening)
        while not self.gripper.done(self._read()):
            self._check_stop()
            time.sleep(self.settings.period)

    # -- the loop ------------------------------------------------------------------------

    def _catch_signals(self):
        self._signal = None
        if threading.current_thread() is not threading.main_thread():
            return lambda: None

        def handler(number, frame):
            self._signal = signal.Signals(number).name

        previous = {n: signal.signal(n, handler) for n in (signal.SIGINT, signal.SIGTERM)}
        return lambda: [signal.signal(n, h) for n, h in previous.items()]

    def _check_stop(self):
        if self._signal:
            raise RunStopped("interrupted", f"{self._signal} received")

    def _read(self) -> BusState:
        """The joints' state, and the gripper's while it is moving (at 115200 Bd every
        servo's bytes count)."""
        ids = self.ids if self.gripper.watch is not None else self.joint_ids
        try:
            state = self.bus.read_state(ids)
        except CommunicationError as exc:
            raise RunStopped("communication", str(exc), exc.servo_id) from None
        except HardwareError as exc:
            raise RunStopped("hardware", str(exc), exc.servo_id) from None
        self._stats.reads += 1
        return state

    def _wait_until(self, deadline: float):
        """Sleep to a monotonic deadline; the last fraction of a millisecond spun."""
        while (left := deadline - time.monotonic()) > 0:
            time.sleep(left - 0.0003 if left > 0.0006 else 0)

    def _write_goals(self, q: np.ndarray):
        if not self.settings.dry_run:
            ticks = self.arm.servos.to_ticks(q)
            try:
                self.bus.sync_write("goal_position", dict(zip(self.joint_ids, ticks.tolist(),
                                                              strict=True)))
            except CommunicationError as exc:
                raise RunStopped("communication", str(exc)) from None

    def _stream(self, segment: _Segment, checks: bool = True,
                observe: list[int] | None = None):
        """Send a segment's goals one per period. With `checks` (not while braking): stop
        requests, faults, the tracking bound and the gripper. Without, the servos in
        `observe` are read for the log, one try each cycle, until a read fails."""
        s, stream = self.settings, segment.stream
        goals = stream.command.goals
        period = s.period
        bar = self._progress(segment.name, len(goals))
        self._event("segment", f"{segment.name}: {len(goals)} cycles")
        base = time.monotonic() + period
        k, sent = 0, set[int]()  # sent: the gripper commands already out (a pause repeats k)
        while k < len(goals):
            scheduled = base + k * period
            self._wait_until(scheduled)
            if checks:
                self._check_stop()
            written = time.monotonic()
            self._stats.jitter.append(written - scheduled)
            if written - scheduled > period:
                # The host stalled past a whole period: the schedule moves on from now, so the
                # goals stay continuous (catching up would write a burst the servos cannot
                # follow); the lateness still counts in the jitter, and in the stalls.
                base += written - scheduled
                self._stats.stalled[segment.name] = (self._stats.stalled.get(segment.name, 0.0)
                                                     + written - scheduled)
            goal = segment.goal_written(k)
            self._write_goals(goal)
            write_s = time.monotonic() - written
            self._stats.cycles += 1
            self._stats.written.setdefault(segment.name, [written, written])[1] = written
            self._expected.add(written - self.t0, goals[k])
            self._last = (goal, stream.velocity[k], stream.acceleration[k])
            record = {"k": self._stats.cycles, "phase": segment.name,
                      "t": round(written - self.t0, 6), "goal": goal.round(6).tolist(),
                      "written": not s.dry_run, "write_ms": round(write_s * 1000, 3)}
            if segment.written is not None:
                record["meant"] = goals[k].round(6).tolist()
            try:
                paused = checks and self._checks(segment, k, record, sent)
                if not checks and observe:
                    observe = self._observe(observe, record)
            finally:  # a cycle whose goals went out is logged, whatever its checks found
                self.log.cycle(**record)
            if paused:
                base += period
                continue
            if k % 10 == 0:
                bar.update(min(10, len(goals) - k))
            k += 1
        bar.close()

    def _observe(self, ids: list[int], record: dict) -> list[int] | None:
        """While braking: the joints' positions for the log, if the bus gives them at once
        (no retries: the brake's goals must not wait); None from the first failure on."""
        retries, self.bus.retries = self.bus.retries, 0
        try:
            state = self.bus.read_state(ids)
        except (ExecutionError, OSError):
            return None
        finally:
            self.bus.retries = retries
        row = np.full(4, CENTER_TICK)  # a joint not read stays None in the log
        for servo_id, ticks in zip(state.ids, state.ticks, strict=True):
            row[self.joint_ids.index(servo_id)] = ticks
        q = self.arm.servos.from_ticks(row)
        record["read_t"] = round(float(np.mean(state.reply_t)) - self.t0, 6)
        record["present"] = [round(float(q[k]), 6) if i in state.ids else None
                             for k, i in enumerate(self.joint_ids)]
        return ids

    def _checks(self, segment: _Segment, k: int, record: dict, sent: set) -> bool:
        """The gripper command due at cycle k, the state read and its checks; True when the
        arm must wait on these goals for the gripper to finish."""
        goals = segment.stream.command.goals
        if k in segment.gripper and k not in sent:
            command = segment.gripper[k]
            self.gripper.command(command.opening, command.action)
            if command.action is not None and command.hold_end is not None:
                # the hold's last cycle: its goals already leave the stop (ruckig aims a
                # period ahead)
                times = segment.stream.command.t
                assert self.gripper.watch is not None  # set up with the first gripper command
                self.gripper.watch.leave = min(int(np.searchsorted(times, command.hold_end - 1e-9)),
                                          len(times) - 1)
            sent.add(k)
        if self._stats.cycles % self.budget.read_every:
            return False
        started = time.monotonic()
        state = self._read()
        record["read_ms"] = round((time.monotonic() - started) * 1000, 3)
        self._check_state(state, record)
        waiting = not self.gripper.done(state)
        # the plan's hold is over (an untimed command's: the goals are about to move on):
        # the arm waits for the gripper on the same goals
        if self.gripper.watch is not None and self.gripper.watch.leave is not None:
            over = k + 1 >= self.gripper.watch.leave
        else:
            over = k + 1 < len(goals) and bool(np.max(np.abs(goals[k + 1] - goals[k]))
                                               > STILL_RAD)
        paused = waiting and over
        if paused and self.gripper.watch is not None and self.gripper.watch.late_since is None:
            self.gripper.watch.late_since = self._now()
        return paused

    def _check_state(self, state: BusState, fields: dict):
        """What was read, into the cycle's log record; the tracking bound checked."""
        q = self.arm.servos.from_ticks(state.ticks[:4])
        t_read = float(np.mean(state.reply_t[:4])) - self.t0
        fields.update({"read_t": round(t_read, 6), "present": q.round(6).tolist(),
                       "velocity": state.velocity[:4].round(4).tolist()})
        if self.gripper_id in state.ids:
            fields["gripper_ticks"] = int(state.ticks[state.ids.index(self.gripper_id)])
        if self.settings.dry_run:
            return
        # anywhere between where the model puts the arm (the goals a lead time ago) and the
        # goal just commanded is on track: a servo faster than the model is no fault
        low, high = self._expected.between(t_read - self.stream_settings.lead_time, t_read)
        error = np.maximum(np.maximum(low - q, q - high), 0.0)
        j = int(np.argmax(error))
        if error[j] > self._stats.worst:
            self._stats.worst, self._stats.worst_servo = float(error[j]), \
                self.joint_ids[j]
        fields["tracking"] = round(float(error[j]), 6)
        if error[j] > self.settings.max_tracking_error:
            raise RunStopped("tracking", f"{self.bus.name(self.joint_ids[j])} is "
                                         f"{error[j]:.4f} rad from where it should be (bound "
                                         f"{self.settings.max_tracking_error} rad): blocked, "
                                         "overloaded or slipping?")

    def _progress(self, name: str, total: int):
        from tqdm import tqdm

        return tqdm(total=total, desc=name, unit="cycle", file=sys.stderr, leave=False,
                    disable=not self.settings.progress)

    def _settle(self):
        """At the end: wait for the joints to stop moving."""
        deadline = self._now() + self.settings.settle_timeout
        while self._now() < deadline:
            state = self._read()
            if not np.any(state.moving[:4]) or self.settings.dry_run:
                return
            time.sleep(self.settings.period)

    # -- stopping ------------------------------------------------------------------------

    def _safe_stop(self, fault: RunStopped):
        """Brake within the limits from the last commanded state, then hold there."""
        self._event("fault", f"{fault.kind}: {fault.message}", sync=True, kind=fault.kind)
        q, v, a = self._last
        brake = braking_stream(self.arm.limits, q, v, a, self.settings.period,
                               self.stream_settings.registers)
        # a suspect bus is not read while braking; a faulted servo no more
        observe = None if fault.kind == "communication" else [
            i for i in self.joint_ids if i != fault.servo]
        try:
            self._stream(_Segment("brake", brake), checks=False, observe=observe)
        except (RunStopped, ExecutionError, OSError) as exc:
            self._event("brake_failed", f"the braking goals could not all be sent: {exc}")
            return
        # the joints trail the last goal by the lag; then the loop's last swing
        time.sleep(2 * self.stream_settings.lead_time)
        still = self.bus.wait_still([i for i in self.joint_ids if i != fault.servo],
                                    self.settings.settle_timeout, 2 * self.settings.period)
        if still is None:  # cannot tell: give it the lag again, then go
            time.sleep(3 * self.stream_settings.lead_time)
        if still is not None and not self.settings.dry_run:
            self._hold_at(still)
        self._event("hold", "holding position with torque on")

    def _hold_at(self, state: BusState):
        """The goals set to where the joints stand: a joint stopped short of its goal (held
        by something) no longer pushes towards it. Compensating, each goal is moved against
        the sag where the joint stands, or a joint under gravity would droop on."""
        ticks = dict(zip(self.joint_ids, self.arm.servos.to_ticks(self._last[0]).tolist(),
                         strict=True))
        ticks.update(zip(state.ids, state.ticks.tolist(), strict=True))
        standing = self.arm.servos.from_ticks(np.array([ticks[i] for i in self.joint_ids]))
        if self.settings.compensate:
            loads = joint_loads(self.arm, standing[None], [0.0], self.params)
            moved = standing - sag(loads, self.params)[0]
            standing = np.where([i in state.ids for i in self.joint_ids], moved, standing)
        ticks.update(zip(self.joint_ids, self.arm.servos.to_ticks(standing).tolist(),
                         strict=True))
        written = time.monotonic()
        try:
            self.bus.sync_write("goal_position", ticks)
        except (ExecutionError, OSError):
            return
        self._stats.cycles += 1
        goal = self.arm.servos.from_ticks(np.array([ticks[i] for i in self.joint_ids]))
        self.log.cycle(k=self._stats.cycles, phase="hold", t=round(written - self.t0, 6),
                       goal=goal.round(6).tolist(), written=True)

    def _final_error(self, streamed: StreamedPlan) -> float | None:
        try:
            state = self.bus.read_state(self.joint_ids)
        except (ExecutionError, OSError):
            return None
        q = self.arm.servos.from_ticks(state.ticks)
        self.log.event(self._now(), "final", present=q.round(6).tolist())
        return float(np.max(np.abs(q - streamed.command.goals[-1])))

    def _summary(self, fault: RunStopped | None, final: float | None) -> RunSummary:
        return self._stats.summary(
            log_path=self.log_path, duration_s=self._now(), period=self.settings.period,
            retries=self.retry_count, final_error_rad=final, events=tuple(self.events),
            fault=None if fault is None else (fault.kind, fault.message),
            dry_run=self.settings.dry_run)

"""What each `tenaci-opt` command does, given its parsed arguments (`parser`)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from ..core.errors import InvalidInputError


def _load_arm(path: str | None):
    from ..robot.arm import Arm
    from ..robot.robot_file import load_robot

    return load_robot(path) if path else Arm.default()


def cmd_demo(args) -> int:
    arm = _load_arm(args.robot)
    out = Path(args.out)
    from ..viz import arm_plots

    if args.demo == "squares":
        from ..studies.squares import trace_all_squares

        squares = trace_all_squares(arm)
        written = [arm_plots.plot_squares(arm, squares, out / "squares.png")]
        if not args.no_animation:
            written.append(arm_plots.animate_squares(arm, squares, out / f"squares.{args.format}"))
    else:
        written = [arm_plots.animate_fk_sweep(arm, out / f"fk_sweep.{args.format}")]
    for path in written:
        print(f"wrote {path}")
    return 0


def cmd_plan(args) -> int:
    from ..pipeline import plan_task
    from ..planners.summary import plan_summary
    from ..plans.plan_file import save_plan

    arm = _load_arm(args.robot)
    planner = args.planner
    chosen = {name: value for name, value in (("threads", args.threads),
                                              ("solver", args.solver),
                                              ("pen_leg_speed", args.pen_leg_speed),
                                              ("pen_lift_speed", args.pen_lift_speed))
              if value is not None}
    if chosen:
        if planner != "optimised":
            name, value = next(iter(chosen.items()))
            raise InvalidInputError(f"--{name.replace('_', '-')} {value}: only the optimised "
                                    f"planner has it (--planner {planner})")
        from ..planners.optimised.planner import OptimisedPlanner
        from ..planners.optimised.solve import OptimiserSettings

        planner = OptimisedPlanner(OptimiserSettings(**chosen))
    first_run = False
    if getattr(planner, "name", planner) == "optimised":
        from ..planners.optimised import first_run as warm

        first_run = warm.solve_uncompiled_until_warm()
        if first_run:
            print("the first optimised plan here: solved with CasADi's own functions, "
                  "which are compiled for the next run once this one is done")
    planned = plan_task(args.task, planner, arm, period=args.period, margin=args.margin)
    path = save_plan(planned.plan, args.out)
    print(plan_summary(planned.plan, str(args.task)))
    print(f"wrote {path}")
    if first_run and warm.start_warm_up(args.task, args.robot) is not None:
        print(f"compiling in the background (log: {warm.warm_up_log()})")
    return 0


def cmd_verify(args) -> int:
    from dataclasses import replace

    from ..pipeline import task_of_plan
    from ..planners.summary import plan_summary
    from ..plans.plan_file import load_plan, save_plan
    from ..verify import verify_plan

    path = Path(args.plan)
    plan = load_plan(path)
    arm = _load_arm(args.robot) if args.robot else _load_arm(None).with_limits(plan.limits)
    task, scene = task_of_plan(plan, path, args.task)
    margin = plan.settings.get("margin_m", 0.0) if args.margin is None else args.margin
    meshes = None
    if args.meshes:
        from ..robot.meshes import load_robotis_meshes

        meshes = load_robotis_meshes(args.meshes)
    plan = replace(plan, verification=verify_plan(plan, arm, scene, margin=margin,
                                                  robot_meshes=meshes, task=task))
    print(plan_summary(plan, str(path)))
    if args.write:
        save_plan(plan, path)
        print(f"updated the verification in {path}")
    return 0 if plan.verification.passed else 1


def cmd_show(args) -> int:
    from ..pipeline import scene_of_plan
    from ..plans.plan_file import load_plan
    from ..viz.plan_plots import show_plan

    path = Path(args.plan)
    plan = load_plan(path)
    other = load_plan(args.compare) if args.compare else None
    arm = _load_arm(args.robot) if args.robot else _load_arm(None).with_limits(plan.limits)
    scene = scene_of_plan(plan, path, args.task)
    print(f"wrote {show_plan(plan, arm, scene, args.out, max_frames=args.frames, other=other)}")
    return 0


def cmd_simulate(args) -> int:
    from ..plans.plan_file import load_plan
    from ..robot.robot_file import load_servo_model
    from ..servo import ServoParams, simulate
    from ..servo.compensation import eased_in, modelled_loads
    from ..servo.streaming import StreamSettings, stream_plan
    from ..servo.tracking import draws, stop_accuracy

    plan = load_plan(args.plan)
    arm = _load_arm(args.robot) if args.robot else _load_arm(None).with_limits(plan.limits)
    params = load_servo_model(args.robot) if args.robot else ServoParams()
    # the stream and the compensation the executor would send
    streamed = stream_plan(plan, arm.limits, StreamSettings.for_servos(params, args.period))
    us = streamed.compute_us
    print(f"{args.plan}: streamed in {len(us)} cycles of {args.period * 1000:g} ms "
          f"({streamed.command.t[-1]:.2f} s with the holds at gripper commands; ruckig "
          f"{np.median(us):.0f} us a cycle)")
    if draws(plan):
        _print_drawing(arm, plan, streamed, params, args)
    loads, params = modelled_loads(arm, plan, streamed.stream_time, params)
    command = (eased_in(streamed.command, loads, streamed.arrival_lag, params)
               if args.compensate else streamed.command)
    response = simulate(command, params, loads=loads)
    for stop in stop_accuracy(arm, plan, response, streamed.stream_time):
        print(f"  {stop.name}: {stop.deviation_mm:.2f} mm off when the plan is there, "
              f"settled in {stop.settling_time:.3f} s")
    return 0


def _print_drawing(arm, plan, streamed, params, args):
    """The pen's error: the nominal model's, or the band's median and worst."""
    from ..studies.drawing_tradeoff import drawing_band, drawing_params, simulated_drawing

    if args.band is True:  # --band without a number: the band's default size
        band = drawing_band(params, seed=args.seed)
    elif args.band:
        band = drawing_band(params, args.band, args.seed)
    else:
        band = [drawing_params(params)]
    whole, _ = simulated_drawing(arm, plan, streamed.command, streamed.stream_time, band,
                                 args.compensate, streamed.arrival_lag)
    how = "compensated goals" if args.compensate else "goals as planned"
    d = whole[0]
    print(f"drawing ({how}): {d.drawing_time:.2f} s; pen tip off the strokes rms "
          f"{d.rms_mm:.3f} mm, max {d.max_mm:.3f} mm; its shape rms {d.shape_rms_mm:.3f} mm, "
          f"max {d.shape_max_mm:.3f} mm (the whole drawing shifted {d.shift_mm:.2f} mm)")
    if args.band:
        print(f"over the band ({len(band)} parameter sets, seed {args.seed}): median / worst")
        for measure, label in (("rms_mm", "rms"), ("max_mm", "max"),
                               ("shape_rms_mm", "shape rms"), ("shape_max_mm", "shape max"),
                               ("shift_mm", "shift")):
            values = [getattr(a, measure) for a in whole]
            print(f"  {label:<10}{np.median(values):8.3f} /{max(values):8.3f} mm")


def cmd_execute(args) -> int:
    from ..hardware.execute.errors import ExecutionFault
    from ..hardware.execute.executor import Executor, ExecutorSettings
    from ..hardware.execute.run_log import free_log_path
    from ..plans.plan_file import load_plan
    from ..robot.robot_file import load_servo_model
    from ..servo import ServoParams

    plan = load_plan(args.plan)  # nothing is opened before the plan reads as a plan
    arm = _load_arm(args.robot)
    params = load_servo_model(args.robot) if args.robot else ServoParams(baud_rate=args.baud)
    settings = ExecutorSettings(
        port=args.port, baud_rate=args.baud, period=args.period,
        max_tracking_error=args.max_tracking_error, move_to_start=args.move_to_start,
        compensate=not args.no_compensate, retries=args.retries,
        dry_run=args.dry_run, allow_unverified=args.allow_unverified,
        allow_other_robot=args.allow_other_robot, progress=sys.stderr.isatty())
    log_path = free_log_path(args.log)
    executor = Executor(arm, settings, log_path, params)
    try:
        summary = executor.run(plan, source=str(args.plan))
    except ExecutionFault as exc:
        print(f"tenaci-opt: stopped: {exc}", file=sys.stderr)
        return 3
    print("\n".join(summary.lines()))
    return 0


def cmd_emulate(args) -> int:
    import signal
    import threading

    from ..hardware.emulator.emulator import BusEmulator
    from ..hardware.emulator.faults import Fault
    from ..robot.robot_file import load_servo_model
    from ..servo import ServoParams

    arm = _load_arm(args.robot)
    params = load_servo_model(args.robot) if args.robot else ServoParams()
    ids = (*arm.servos.joint_ids, arm.gripper.servo_id)
    start = {}
    if args.at:
        from ..plans.plan_file import load_plan

        plan = load_plan(args.at)
        ticks = arm.servos.to_ticks(plan.stages[0].q[0]) if plan.stages else []
        start = dict(zip(arm.servos.joint_ids, (int(t) for t in ticks), strict=False))
        if plan.waypoints:
            start[arm.gripper.servo_id] = arm.gripper.ticks(plan.waypoints[0].gripper)
    faults = tuple(Fault.parse(text) for text in args.fault)
    done = threading.Event()
    for number in (signal.SIGINT, signal.SIGTERM):
        signal.signal(number, lambda *_: done.set())
    with BusEmulator(ids=ids, baud_rate=args.baud, params=params, faults=faults,
                     start_ticks=start, keep_packets=False, record=args.record,
                     grip_width=args.grip_width,
                     arm=arm) as bus:
        print(f"emulated bus on {bus.path} (servos {', '.join(map(str, ids))}, XM430-W350, "
              f"{args.baud} Bd); Ctrl-C to stop", flush=True)
        print(f"  tenaci-opt execute PLAN --port {bus.path} --baud {args.baud}", flush=True)
        done.wait()
    return 0


def cmd_show_run(args) -> int:
    from ..hardware.execute.run_log import load_run_log
    from ..viz.arm_plots import plot_run

    print(f"wrote {plot_run(load_run_log(args.log), args.out)}")
    return 0


def _toml_number(value) -> str:
    """A number as a robot file reads it back: an integer stays one (1000000, not 1e+06)."""
    if isinstance(value, int):  # a bool too: the robot file reads quantise as 0 or 1
        return str(int(value))
    return repr(float(f"{value:.6g}"))


def cmd_calibrate(args) -> int:
    from dataclasses import fields as dataclass_fields

    from ..hardware.execute.run_log import load_run_log
    from ..robot.robot_file import load_servo_model
    from ..servo import ServoParams
    from ..servo.calibrate import fit_servo_model

    log = load_run_log(args.log)
    start = load_servo_model(args.robot) if args.robot else ServoParams(
        baud_rate=int(log.header.get("baud", 1_000_000)))
    fit = fit_servo_model(log.servo_log(), start, _load_arm(args.robot))
    print(f"{args.log}: fitted to {len(log.cycles)} cycles; present-position residual "
          f"{fit.rms_rad * 1000:.2f} mrad rms (was {fit.rms_rad_before * 1000:.2f} with the "
          f"starting values), {fit.iterations} evaluations")
    print("  per joint: " + ", ".join(f"joint {j + 1} {r * 1000:.2f}"
                                      for j, r in enumerate(fit.rms_rad_per_joint)) + " mrad rms")
    print("[servo_model]   # paste into your robot file")
    for f in dataclass_fields(ServoParams):
        value = getattr(fit.params, f.name)
        text = f"[{', '.join(map(_toml_number, value))}]" if isinstance(value, tuple) \
            else _toml_number(value)
        print(f"{f.name} = {text}{_fit_note(f.name, fit)}")
    return 0


def _fit_note(name: str, fit) -> str:
    """What the calibration did with a parameter, as a comment for the robot file."""
    from ..servo.calibrate import PER_JOINT_FITTED

    if name not in fit.fitted:
        return ""
    if name not in PER_JOINT_FITTED:
        return "   # fitted"
    stood = f"; joint {', '.join(map(str, fit.stood))} kept: it did not move" if fit.stood else ""
    return "   # fitted per joint" + stood


def cmd_batch(args) -> int:
    from ..batch.layouts import generate_layouts
    from ..batch.rows import summary_table
    from ..batch.runner import run_batch

    out = Path(args.out)
    tasks = list(args.tasks)
    if args.generate is not None:
        tasks += generate_layouts(args.generate, args.seed, out / "problems",
                                  _load_arm(args.robot))
    if not tasks:
        raise InvalidInputError("batch: give task files, or --generate N")
    result = run_batch(tasks, args.planner, out, workers=args.workers,
                       scheduler=args.scheduler, robot=args.robot,
                       progress=sys.stderr.isatty())
    where = f"Dask at {args.scheduler}" if args.scheduler else "local workers"
    print(f"{len(result.rows)} problems ({result.skipped} done before, skipped), on {where}")
    print(summary_table(result.rows))
    print(f"wrote {result.summary_path}")
    return 0

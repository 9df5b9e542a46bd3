"""The `tenaci-opt` command line's shape: its commands and their arguments, each checked
as it is parsed (`core.cli_values`), and the handler each command runs (`commands`)."""

from __future__ import annotations

import argparse

from ..core import cli_values as values
from .commands import (
    cmd_batch,
    cmd_calibrate,
    cmd_demo,
    cmd_emulate,
    cmd_execute,
    cmd_plan,
    cmd_show,
    cmd_show_run,
    cmd_simulate,
    cmd_verify,
)


def _retries(text: str) -> int:
    from ..hardware.execute.settings import MAX_RETRIES

    return values.whole_within(text, 0, MAX_RETRIES, "retries")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="tenaci-opt",
        description="Trajectory planning for the ROBOTIS OpenMANIPULATOR-X.",
    )
    parser.add_argument("-v", "--verbose", action="count", default=0,
                        help="say what the planners, the batch and the executor do (-vv: more)")
    sub = parser.add_subparsers(dest="command", required=True)

    demo = sub.add_parser("demo", help="graphical simulations of the arm model")
    demo.add_argument(
        "demo",
        choices=["squares", "fk-sweep"],
        help="squares: the IK demo in each Cartesian plane; fk-sweep: FK animation",
    )
    demo.add_argument("--out", default="out", help="output folder (default: out)")
    demo.add_argument("--robot", help="robot file (TOML); default: the built-in arm")
    demo.add_argument(
        "--format",
        choices=["gif", "mp4"],
        default="gif",
        help="animation format (mp4 needs ffmpeg)",
    )
    demo.add_argument("--no-animation", action="store_true", help="only the still picture")
    demo.set_defaults(handler=cmd_demo)

    from ..planners import planner_names

    plan = sub.add_parser("plan", help="plan a task file and verify the plan")
    plan.add_argument("task", help="task file (TOML), e.g. tasks/2c-demo-day.toml")
    plan.add_argument("--planner", default="baseline", choices=planner_names())
    plan.add_argument("--out", default="plan.json", help="plan file to write (default plan.json)")
    plan.add_argument("--robot", help="robot file (TOML); default: the built-in arm")
    plan.add_argument("--period", type=values.positive, default=None,
                      help="set-point period in s (default: the planner's; 0.05 s, the "
                           "reference's, for the baselines, 0.01 s for optimised)")
    plan.add_argument("--threads", type=values.whole, default=None,
                      help="optimised planner: motions solved at once (default 2)")
    plan.add_argument("--solver", choices=("fatrop", "ipopt"), default=None,
                      help="optimised planner: fatrop (the default), which hands a motion it "
                           "fails to IPOPT, or IPOPT alone; the plan records each motion's")
    plan.add_argument("--pen-leg-speed", type=values.positive, default=None, metavar="M_PER_S",
                      help="optimised planner: land and lift the pen at most this fast "
                           "(default: as fast as the joints allow; 0.02 leaves no tail)")
    plan.add_argument("--pen-lift-speed", type=values.positive, default=None, metavar="M_PER_S",
                      help="optimised planner: lift the pen at most this fast (default: as "
                           "--pen-leg-speed; the drawing trade-off lifts at 0.04)")
    plan.add_argument("--margin", type=values.non_negative, default=None,
                      help="clearance (m) below which verification fails in transit "
                           "(default: the planner's; 0 for the baselines, 0.005 for optimised)")
    plan.set_defaults(handler=cmd_plan)

    verify = sub.add_parser("verify", help="re-check a plan file (exit 1 if it fails)")
    verify.add_argument("plan")
    verify.add_argument("--task", help="task file, if not the one the plan names")
    verify.add_argument("--robot", help="robot file; default: the plan's limits")
    verify.add_argument("--margin", type=values.non_negative, default=None)
    verify.add_argument("--write", action="store_true", help="store the new verification")
    verify.add_argument("--meshes", help="folder with the official ROBOTIS STL meshes: check "
                                         "the arm with them instead of the built-in boxes")
    verify.set_defaults(handler=cmd_verify)

    simulate = sub.add_parser("simulate", help="stream a plan (ruckig) through the servo model "
                                                "and say how well the arm would follow it")
    simulate.add_argument("plan")
    simulate.add_argument("--robot", help="robot file: limits and [servo_model]")
    simulate.add_argument("--period", type=values.positive, default=0.01,
                          help="stream period in s (default 0.01)")
    # without N, the band's own default size (servo/band.py), which the parser does not import
    simulate.add_argument("--band", type=values.band_samples, nargs="?", const=True, default=0,
                          metavar="N", help="a drawing's error over N parameter sets of the "
                                            "servo model's band (default 24): median and worst")
    simulate.add_argument("--seed", type=int, default=0, help="of the band's sample")
    simulate.add_argument("--compensate", action="store_true",
                          help="pre-compensate the goals for the modelled sag and backlash")
    simulate.set_defaults(handler=cmd_simulate)

    execute = sub.add_parser("execute", help="run a verified plan on the arm (or the emulator)")
    execute.add_argument("plan")
    execute.add_argument("--port", required=True, help="serial port, e.g. /dev/ttyUSB0")
    execute.add_argument("--baud", type=values.baud, default=1_000_000,
                         help="bus baud rate (default 1000000, ROBOTIS's; the lab robots ran "
                              "at 115200)")
    execute.add_argument("--robot", help="robot file: limits, ids, calibration, servo model")
    execute.add_argument("--period", type=values.positive, default=0.01,
                         help="s between goal writes (default 0.01)")
    execute.add_argument("--log", default="run.log",
                         help="run log to write (default run.log; never overwritten: run-2.log "
                              "and so on)")
    execute.add_argument("--dry-run", action="store_true",
                         help="everything but the writes that move servos")
    execute.add_argument("--move-to-start", action="store_true",
                         help="if the arm is away from the plan's start, go there slowly first")
    execute.add_argument("--no-compensate", action="store_true",
                         help="write the plan's goals as they are, not moved against the "
                              "modelled sag and backlash (docs/servo-model.md)")
    execute.add_argument("--max-tracking-error", type=values.positive, default=0.15,
                         help="rad a joint may lag where it should be before the run stops")
    execute.add_argument("--retries", type=_retries, default=3,
                         help="times a transaction is tried again when its reply does not "
                              "come or comes corrupt, before the run stops (default 3; at most 10)")
    execute.add_argument("--allow-unverified", action="store_true",
                         help="run a plan that has no verification or failed it")
    execute.add_argument("--allow-other-robot", action="store_true",
                         help="run a plan made for other limits or calibration")
    execute.set_defaults(handler=cmd_execute)

    emulate = sub.add_parser("emulate", help="a Protocol 2.0 bus of emulated XM430-W350s on a "
                                              "pseudo-terminal, for execute --port")
    emulate.add_argument("--baud", type=values.baud, default=1_000_000)
    emulate.add_argument("--robot", help="robot file: servo ids and [servo_model]")
    emulate.add_argument("--at", help="a plan file: start the servos at its start")
    emulate.add_argument("--fault", action="append", default=[],
                         help="inject a fault, KIND:ID@SECONDS[xCOUNT] from the motion's start, "
                              "e.g. overload:12@2.5, drop:13@1x3, crc:11@1, late:12@1x2, "
                              "vanish:14@2, stall:12@1 (repeatable)")
    emulate.add_argument("--record", help="log every instruction packet received to this "
                                          "file (JSON lines: time, id, instruction, bytes)")
    emulate.add_argument("--grip-width", type=values.grip_width, default=0.025,
                         help="m across what the gripper closes on: its fingers stop on the "
                              "faces and squeeze (default the coursework's 0.025 m cubes; a "
                              "comma-separated list: one per closing, in turn; 'none': "
                              "nothing)")
    emulate.set_defaults(handler=cmd_emulate)

    batch = sub.add_parser("batch", help="plan many task files or generated layouts: one plan "
                                          "and one summary row each")
    batch.add_argument("tasks", nargs="*", help="task files (TOML)")
    batch.add_argument("--planner", default="optimised", choices=planner_names())
    batch.add_argument("--out", required=True, help="output folder: plans/, summary.csv")
    batch.add_argument("--generate", type=int, help="also plan N random coursework layouts")
    batch.add_argument("--seed", type=int, default=0, help="seed of --generate (default 0)")
    batch.add_argument("--workers", type=int, help="local worker processes (default: one per "
                                                   "core)")
    batch.add_argument("--scheduler", help="a Dask scheduler, tcp://HOST:PORT: run the jobs "
                                           "on its cluster instead")
    batch.add_argument("--robot", help="robot file (TOML); default: the built-in arm")
    batch.set_defaults(handler=cmd_batch)

    show_run = sub.add_parser("show-run", help="draw a run log: goals, present positions, "
                                                "tracking error, events")
    show_run.add_argument("log")
    show_run.add_argument("--out", default="run.png")
    show_run.set_defaults(handler=cmd_show_run)

    calibrate = sub.add_parser("calibrate", help="fit the servo model to a run log")
    calibrate.add_argument("log")
    calibrate.add_argument("--robot", help="robot file whose [servo_model] to start from")
    calibrate.set_defaults(handler=cmd_calibrate)

    show = sub.add_parser("show", help="draw a plan: scene, arm, tool path, clearance")
    show.add_argument("plan")
    show.add_argument("compare", nargs="?", help="a second plan of the same task, drawn beside")
    show.add_argument("--out", default="plan.png", help=".png for a still, .gif/.mp4 animated")
    show.add_argument("--task", help="task file, if not the one the plan names")
    show.add_argument("--robot", help="robot file; default: the plan's limits")
    show.add_argument("--frames", type=int, default=300, help="animation frames at most")
    show.set_defaults(handler=cmd_show)
    return parser

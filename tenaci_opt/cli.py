"""The `tenaci-opt` command line."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .errors import TenaciError


def _load_arm(path: str | None):
    from .arm import Arm

    return Arm.from_toml(path) if path else Arm.default()


def cmd_demo(args) -> int:
    arm = _load_arm(args.robot)
    out = Path(args.out)
    from . import plotting

    if args.demo == "squares":
        from .squares import trace_all_squares

        squares = trace_all_squares(arm)
        written = [plotting.plot_squares(arm, squares, out / "squares.png")]
        if not args.no_animation:
            written.append(plotting.animate_squares(arm, squares, out / f"squares.{args.format}"))
    else:
        written = [plotting.animate_fk_sweep(arm, out / f"fk_sweep.{args.format}")]
    for path in written:
        print(f"wrote {path}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="tenaci-opt",
        description="Trajectory planning for the ROBOTIS OpenMANIPULATOR-X.",
    )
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
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.handler(args)
    except TenaciError as exc:
        print(f"tenaci-opt: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("tenaci-opt: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())

"""The `tenaci-opt` command line: parse (`parser`), run the command (`commands`),
and turn the project's errors into a message and an exit code."""

from __future__ import annotations

import logging
import os
import sys

from ..core.errors import TenaciError
from .parser import build_parser

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.verbose:  # the project's own loggers only, not every library's
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("%(name)s: %(message)s"))
        logger = logging.getLogger("tenaci_opt")
        logger.addHandler(handler)
        logger.setLevel(logging.INFO if args.verbose == 1 else logging.DEBUG)
    try:
        code = args.handler(args)
        sys.stdout.flush()  # here, so that a reader gone away is caught below, not at exit
        return code
    except TenaciError as exc:
        print(f"tenaci-opt: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("tenaci-opt: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader went away (`... | head`): the rest of the output has nowhere to go, and
        # Python's own flush at exit would fail on it too
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141

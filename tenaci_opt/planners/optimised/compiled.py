"""Small CasADi functions compiled to C where a C compiler is at hand, through ccache so that
a new process finds what an earlier one compiled.

The knot functions' derivatives (what the solvers evaluate every iteration) run about 4.5
times as fast compiled with -O1 as in CasADi's SX virtual machine (-O2 is no faster, -O0
3 times slower than -O1; measured on a 25-knot motion's Hessian). Compiling them takes a few
seconds each, once per machine: ccache keeps the objects (in `cache_dir()`), keyed by the
generated source, which CasADi writes the same way every time.

Without a compiler (or with TENACI_OPT_COMPILE=0) the functions stay CasADi's own and each
NLP is expanded into one graph (`transcription`): the same results, slower. A compiler that
fails leaves the function CasADi's own, with a warning.
"""

from __future__ import annotations

import atexit
import os
import shlex
import shutil
import sys
import tempfile
import threading
import warnings
from contextlib import contextmanager
from functools import cache
from pathlib import Path
from typing import Any

import casadi as ca

FLAGS = ["-O1"]
_WORKING_DIRECTORY = threading.RLock()
_expanding = True  # see `expands`: one process's choice


def expands() -> bool:
    """Whether an NLP of uncompiled functions is expanded into one graph. Expanded, it
    evaluates faster and builds more slowly, which pays when a process solves many motions;
    `interpret_only` turns it off for a process that plans once."""
    return compiler() is None and _expanding


def interpret_only() -> None:
    """This process compiles nothing and expands nothing: CasADi interprets the knot
    functions as they are (the quickest for one plan in a new process, docs/optimiser.md)."""
    global _expanding
    os.environ["TENACI_OPT_COMPILE"] = "0"
    compiler.cache_clear()
    _expanding = False


def cache_dir() -> Path:
    """Where compiled objects are kept: $TENACI_OPT_CACHE, else the user's cache folder."""
    if os.environ.get("TENACI_OPT_CACHE"):
        return Path(os.environ["TENACI_OPT_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "tenaci-opt"


@cache
def compiler() -> str | None:
    """The shell command that compiles one C file, or None: compile nothing."""
    if os.environ.get("TENACI_OPT_COMPILE") == "0":
        return None
    cc = os.environ.get("CC") or shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        return None
    # the ccache wheel puts its program beside this interpreter (a venv not activated
    # keeps it off PATH)
    beside = Path(sys.executable).with_name("ccache")
    ccache = str(beside) if beside.exists() else shutil.which("ccache")
    if ccache is None:
        return shlex.quote(cc)
    # the sources sit in a scratch folder of each process's own: paths relative to it, and
    # the folder left out of the key, so that the next process finds the objects
    settings = {"CCACHE_DIR": str(cache_dir() / "ccache"), "CCACHE_BASEDIR": _scratch(),
                "CCACHE_NOHASHDIR": "1"}
    assignments = " ".join(f"{key}={shlex.quote(value)}" for key, value in settings.items())
    return f"{assignments} {shlex.quote(ccache)} {shlex.quote(cc)}"


def function(name: str, inputs: list, outputs: list, variables: int = 1) -> ca.Function:
    """A CasADi function, compiled (with every derivative CasADi later makes of it) if a
    compiler is at hand. `name` must be a C identifier. Only the first `variables` inputs are
    differentiated: the others are data (the solver's parameters), whose sensitivities its
    derivatives would otherwise compute and throw away (measured on 8 sphere-box pairs: the
    Hessian's kernel 6258 instructions instead of 11030, the Jacobian's 2842 instead of 4430)."""
    differentiable = [i < variables for i in range(len(inputs))]
    command = compiler()
    if command is None:
        return ca.Function(name, inputs, outputs, {"is_diff_in": differentiable})
    options: dict[str, Any] = {"is_diff_in": differentiable, "jit": True, "jit_name": name,
               "jit_temp_suffix": False, "jit_cleanup": False, "compiler": "shell",
               # the scratch folder goes when this process ends, files and all
               "jit_options": {"flags": FLAGS, "compiler": command, "verbose": False,
                               "cleanup": False}}
    if _linker() is not None:  # ld itself: 3 ms a library where the gcc driver takes 14
        options["jit_options"]["linker"] = _linker()
    with compiling():
        try:
            return ca.Function(name, inputs, outputs, options)
        except RuntimeError as exc:
            warnings.warn(f"compiling {name} with {command!r} failed ({str(exc).strip()[-200:]}); "
                          "it stays uncompiled (slower). TENACI_OPT_COMPILE=0 turns compiling "
                          "off", RuntimeWarning, stacklevel=2)
            return ca.Function(name, inputs, outputs)


@contextmanager
def compiling():
    """CasADi writes the source of a function it compiles into the working directory, under
    the function's name (derivatives too, when a solver is built from them): a directory of
    this process's own meanwhile, so that nothing lands in the user's and two processes
    compiling the same function do not write the same file."""
    if compiler() is None:
        yield
        return
    with _WORKING_DIRECTORY:  # one per process: threads take turns
        before = os.getcwd()
        os.chdir(_scratch())
        try:
            yield
        finally:
            os.chdir(before)


@cache
def _linker() -> str | None:
    linker = shutil.which("ld")
    return None if linker is None else shlex.quote(linker)


@cache
def _scratch() -> str:
    folder = tempfile.mkdtemp(prefix="tenaci-opt-compile-")
    atexit.register(shutil.rmtree, folder, True)
    return folder

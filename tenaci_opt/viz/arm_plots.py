"""Drawings and animations of the arm (matplotlib, headless Agg backend unless the caller
chose one, as a notebook's inline backend).

The only module that imports matplotlib, so the planner itself stays light.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import matplotlib

if "matplotlib.pyplot" not in sys.modules and not os.environ.get("MPLBACKEND"):
    matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib import animation  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

from ..core.atomic_io import OutputError, write_bytes_atomic
from ..robot.arm import Arm
from ..studies.squares import TracedSquare

AXIS_COLOURS = ("tab:red", "tab:green", "tab:blue")  # frame x, y, z
SQUARE_COLOURS = {"Y-Z": "tab:purple", "X-Y": "tab:orange", "X-Z": "tab:cyan"}
LINK_COLOUR = "0.25"
# (elevation, azimuth) that look at each square's plane nearly face-on
SQUARE_VIEWS = {"Y-Z": (12, 0), "X-Y": (80, -90), "X-Z": (12, -90)}


def new_3d_axes(fig, position=111, limits=((-0.3, 0.3), (-0.3, 0.3), (0.0, 0.4))):
    ax = fig.add_subplot(position, projection="3d")
    ax.set_xlim(*limits[0])
    ax.set_ylim(*limits[1])
    ax.set_zlim(*limits[2])
    ax.set_box_aspect([hi - lo for lo, hi in limits])
    ax.set_proj_type("ortho")  # squares stay square on screen
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(4))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    return ax


class ArmDrawing:
    """The arm on a 3D axes as thick link lines with x/y/z frames at each joint; update(q)
    moves it (for animations) without rebuilding the artists."""

    def __init__(self, ax, arm: Arm, frame_length: float = 0.035):
        self.ax = ax
        self.arm = arm
        self.frame_length = frame_length
        (self.links,) = ax.plot(
            [], [], [], "-o", color=LINK_COLOUR, lw=5, ms=6, solid_capstyle="round"
        )
        n_frames = len(arm.frame_names) + 1  # plus the world frame at the base
        self.axes_lines = [
            [ax.plot([], [], [], color=c, lw=1.8)[0] for c in AXIS_COLOURS] for _ in range(n_frames)
        ]

    def update(self, q) -> None:
        frames = self.arm.link_frames(q)
        frames = np.concatenate([np.eye(4)[None], frames])
        origins = frames[:, :3, 3]
        self.links.set_data_3d(origins[:, 0], origins[:, 1], origins[:, 2])
        for frame, lines in zip(frames, self.axes_lines, strict=True):
            for k, line in enumerate(lines):
                tip = frame[:3, 3] + self.frame_length * frame[:3, k]
                line.set_data_3d(*np.stack([frame[:3, 3], tip], axis=1))


def save_figure(fig, path: str | Path) -> Path:
    """Render to memory, then write atomically (a crash leaves no half-written PNG)."""
    from io import BytesIO

    buffer = BytesIO()
    fig.savefig(buffer, format=Path(path).suffix.lstrip(".") or "png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return write_bytes_atomic(path, buffer.getvalue())


def animation_writer(path: str | Path, fps: int) -> animation.AbstractMovieWriter:
    """GIF (Pillow) or MP4 (ffmpeg, if installed); checked before any frame is drawn."""
    suffix = Path(path).suffix.lower()
    if suffix == ".gif":
        return animation.PillowWriter(fps=fps)
    if suffix == ".mp4":
        if not animation.FFMpegWriter.isAvailable():
            raise OutputError(f"{path}: MP4 needs ffmpeg, which is not installed; use .gif")
        return animation.FFMpegWriter(fps=fps)
    raise OutputError(f"{path}: unknown animation format {suffix!r}; allowed: .gif, .mp4")


def save_animation(fig, draw, frames, path: str | Path, fps: int) -> Path:
    """Animate `draw(frame)` over `frames`, written to a temporary name then moved."""
    path = Path(path)
    temporary = path.with_name(f".{path.stem}.partial{path.suffix}")
    try:
        writer = animation_writer(path, fps)
        path.parent.mkdir(parents=True, exist_ok=True)
        animation.FuncAnimation(fig, draw, frames=frames, blit=False).save(temporary, writer=writer)
        temporary.replace(path)
    except OSError as exc:
        raise OutputError(f"{path}: cannot write ({exc.strerror})") from None
    finally:
        temporary.unlink(missing_ok=True)
        plt.close(fig)
    return path


def plot_squares(arm: Arm, squares: list[TracedSquare], path: str | Path) -> Path:
    """The report's Figure 2: one panel per plane, the arm at the first corner, the TCP
    samples as dots, each square in its own colour."""
    fig = plt.figure(figsize=(15, 5.2))
    for k, square in enumerate(squares):
        ax = new_3d_axes(fig, 131 + k, limits=((-0.15, 0.15), (-0.1, 0.3), (0.0, 0.3)))
        ArmDrawing(ax, arm).update(square.q[0])
        colour = SQUARE_COLOURS.get(square.plane, "tab:orange")
        ax.plot(*square.tcp.T, ".", color=colour, ms=4, label="TCP samples (FK of IK)")
        ax.plot(*square.corners.T, "--", color=colour, lw=0.8, alpha=0.7, label="commanded")
        ax.set_title(f"{square.plane} plane")
        elev, azim = SQUARE_VIEWS.get(square.plane, (25, -60))
        ax.view_init(elev=elev, azim=azim)
        ax.legend(loc="upper left", fontsize=7)
    return save_figure(fig, path)


def animate_squares(
    arm: Arm, squares: list[TracedSquare], path: str | Path, fps: int = 20, stride: int = 2
) -> Path:
    """The arm tracing each square in turn, the trace growing behind the TCP."""
    fig = plt.figure(figsize=(6, 6))
    ax = new_3d_axes(fig)
    ax.view_init(elev=25, azim=-50)
    drawing = ArmDrawing(ax, arm)
    traces = [
        ax.plot([], [], [], ".", ms=3, color=SQUARE_COLOURS.get(s.plane, "k"), label=s.plane)[0]
        for s in squares
    ]
    ax.legend(loc="upper left")
    frames = [(k, i) for k, s in enumerate(squares) for i in range(0, len(s.q), stride)]

    def draw(frame):
        k, i = frame
        drawing.update(squares[k].q[i])
        for j, trace in enumerate(traces):
            upto = len(squares[j].q) if j < k else (i + 1 if j == k else 0)
            trace.set_data_3d(*squares[j].tcp[:upto].T)
        return []

    return save_animation(fig, draw, frames, path, fps)


def fk_sweep_configurations(arm: Arm, steps: int = 15) -> np.ndarray:
    """(n, 4) joints incremented one at a time: each joint out to a third of its range
    and back, the others held at 0."""
    sequence = []
    for j in range(4):
        amplitude = 0.35 * min(abs(arm.limits.lower[j]), abs(arm.limits.upper[j]))
        ramp = np.concatenate([np.linspace(0, amplitude, steps), np.linspace(amplitude, 0, steps)])
        q = np.zeros((ramp.size, 4))
        q[:, j] = ramp
        sequence.append(q)
    return np.concatenate(sequence)


def animate_fk_sweep(arm: Arm, path: str | Path, fps: int = 15, steps: int = 15) -> Path:
    """FK sweep: each joint in turn, with the frames of every link drawn."""
    configurations = fk_sweep_configurations(arm, steps)
    fig = plt.figure(figsize=(6, 6))
    ax = new_3d_axes(fig)
    ax.view_init(elev=25, azim=-50)
    drawing = ArmDrawing(ax, arm)
    title = ax.set_title("")

    def draw(i):
        q = configurations[i]
        drawing.update(q)
        title.set_text("q = [" + ", ".join(f"{v:+.2f}" for v in q) + "] rad")
        return []

    return save_animation(fig, draw, range(len(configurations)), path, fps)


def plot_configuration(arm: Arm, q, path: str | Path) -> Path:
    """A still of the arm at q with its frames."""
    fig = plt.figure(figsize=(6, 6))
    ax = new_3d_axes(fig)
    ArmDrawing(ax, arm).update(q)
    return save_figure(fig, path)


def plot_tradeoff(series: dict[str, list], path: str | Path, reference_time: float | None = None,
                  title: str = "Drawing accuracy against time (servo model's band)",
                  measure: str = "shape_max_mm") -> Path:
    """One `DrawingAccuracy` measure (log scale) against the time the arm takes: the band's
    median (left) and worst case (right), one line per series (name -> TradeoffPoints, as
    `drawing_tradeoff` makes them)."""
    fig, (median_axes, worst_axes) = plt.subplots(1, 2, figsize=(11, 4.2), sharex=True,
                                                  sharey=True)
    for name, points in series.items():
        points = sorted(points, key=lambda p: p.task_time)
        times = [p.task_time for p in points]
        median_axes.plot(times, [p.median(measure) for p in points], "o-", label=name)
        worst_axes.plot(times, [p.worst(measure) for p in points], "o-", label=name)
    label = measure.removesuffix("_mm").replace("_", " ")
    for axes, what in ((median_axes, "median"), (worst_axes, "worst case")):
        axes.set_yscale("log")
        axes.set_xlabel("time the arm takes (s)")
        axes.set_ylabel(f"pen {label} (mm), {what} of the band")
        axes.grid(True, which="both", alpha=0.3)
        axes.axhline(0.5, color="tab:red", linestyle="--", lw=0.8, label="a pen line (0.5 mm)")
        if reference_time is not None:
            axes.axvline(reference_time, color="grey", linestyle=":", label="reference 27 s")
    median_axes.legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    saved = save_figure(fig, path)
    plt.close(fig)
    return saved


def plot_run(log, path: str | Path) -> Path:
    """A run log drawn: each joint's goals and present positions over time, the tracking
    error against the bound, and the events (gripper commands, faults) as vertical lines."""
    cycles = [c for c in log.cycles if c.get("present") is not None]
    if not cycles:
        raise OutputError(f"{log.path}: the log has no present positions to draw")
    t_goal = np.array([c["t"] for c in log.cycles])
    goals = np.array([c["goal"] for c in log.cycles])
    t_read = np.array([c["read_t"] for c in cycles])
    present = np.array([[np.nan if v is None else v for v in c["present"]] for c in cycles])
    tracking = np.array([c.get("tracking", np.nan) for c in cycles])
    fig, axes = plt.subplots(5, 1, figsize=(11, 9), sharex=True)
    for j in range(4):
        axes[j].plot(t_goal, goals[:, j], lw=1.0, color="0.6", label="goal")
        axes[j].plot(t_read, present[:, j], lw=0.9, color="tab:blue", label="present")
        axes[j].set_ylabel(f"q{j + 1} (rad)")
    axes[0].legend(fontsize=8, loc="upper right")
    axes[4].plot(t_read, tracking * 1000, lw=0.9, color="tab:red")
    axes[4].set_ylabel("tracking (mrad)")
    axes[4].set_xlabel("time since the run began (s)")
    for event in log.events:
        colour = {"gripper": "tab:green", "fault": "tab:red"}.get(event["event"])
        if colour:
            for ax in axes:
                ax.axvline(event["t"], color=colour, lw=0.7, alpha=0.6)
    summary = log.summary or {}
    status = "completed" if summary.get("completed") else f"stopped: {summary.get('fault_kind')}"
    fig.suptitle(f"{Path(str(log.header.get('plan', ''))).name} on {log.header.get('port')}: "
                 f"{status}; green: gripper commands, red: a fault")
    fig.tight_layout()
    return save_figure(fig, path)

"""`tenaci-opt show`: the scene, the arm and the tool path of a plan, with clearance over
time; a PNG still or a GIF/MP4 animation (matplotlib, Agg)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .arm import Arm
from .atomic_io import OutputError
from .plan import Plan
from .plotting import (
    ArmDrawing,
    animation_writer,
    new_3d_axes,
    plt,
    save_animation,
    save_figure,
)
from .scene import Scene
from .verify.clearance_check import clearance_with_series
from .verify.events import replay

KIND_COLOURS = {"cube": "tab:red", "holder": "0.6", "pen": "tab:blue", "prop": "tab:olive",
                "base": "0.3"}
LIMITS = ((-0.25, 0.25), (-0.1, 0.3), (0.0, 0.3))


def _draw_object(ax, obj, pose=None, alpha=0.35):
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    artists = []
    for primitive in obj.moved_to(obj.pose if pose is None else pose).world_primitives():
        mesh = primitive.mesh()
        collection = Poly3DCollection(mesh.vertices[mesh.faces], alpha=alpha,
                                      facecolor=KIND_COLOURS.get(obj.kind, "0.5"),
                                      edgecolor="none")
        ax.add_collection3d(collection)
        artists.append(collection)
    return artists


def _timeline(plan: Plan):
    """Global time of every set-point (stages back to back) and its stage index."""
    times, stages, offset = [], [], 0.0
    for k, stage in enumerate(plan.stages):
        times.append(stage.t + offset)
        stages.append(np.full(stage.t.size, k))
        offset += stage.duration
    return np.concatenate(times), np.concatenate(stages)


def _base_figure(plan: Plan, arm: Arm, scene: Scene, draw_objects: bool = True):
    report, series = clearance_with_series(plan, arm, scene, continuous=False)
    times, stage_of = _timeline(plan)
    q = np.concatenate([s.q for s in plan.stages])
    tcp = arm.fk(q)[:, :3, 3]
    clearance = np.concatenate(series.distances)
    fig = plt.figure(figsize=(13, 6))
    ax = new_3d_axes(fig, 121, limits=LIMITS)
    ax.view_init(elev=28, azim=-60)
    if draw_objects:
        for obj in scene.objects:
            _draw_object(ax, obj)
    colours = plt.cm.viridis(np.linspace(0, 1, len(plan.stages)))
    for k in range(len(plan.stages)):
        mine = stage_of == k
        ax.plot(*tcp[mine].T, ".-", ms=2, lw=0.8, color=colours[k])
    verdict = "PASSED" if plan.verification.passed else "FAILED"
    ax.set_title(f"{plan.planner}: {plan.duration:.2f} s, verification {verdict}")
    fig.subplots_adjust(wspace=0.35)
    graph = fig.add_subplot(122)
    graph.plot(times, clearance * 1000, lw=1.2, color="tab:blue", label="clearance (set-points)")
    graph.axhline(0, color="tab:red", lw=1)
    graph.fill_between(times, clearance * 1000, 0, where=clearance < 0, color="tab:red",
                       alpha=0.3, label="contact")
    graph.set_xlabel("time (s), stages back to back")
    graph.set_ylabel("clearance (mm, capped at 30)")
    graph.set_title("closest approach of the arm, fingers and carried object")
    graph.legend(loc="lower right", fontsize=8)
    graph.grid(alpha=0.3)
    return fig, ax, graph, q, times, report


def show_plan(plan: Plan, arm: Arm, scene: Scene, out: str | Path,
              max_frames: int = 300) -> Path:
    out = Path(out)
    if out.suffix.lower() in (".gif", ".mp4"):
        return animate_plan(plan, arm, scene, out, max_frames=max_frames)
    if out.suffix.lower() != ".png":
        raise OutputError(f"{out}: unknown picture format {out.suffix!r}; allowed: .png, .gif, "
                          ".mp4")
    fig, ax, _, q, _, _ = _base_figure(plan, arm, scene)
    ArmDrawing(ax, arm).update(q[0])
    return save_figure(fig, out)


def animate_plan(plan: Plan, arm: Arm, scene: Scene, out: Path, fps: int = 20,
                 max_frames: int = 400) -> Path:
    animation_writer(out, fps)  # refuse a bad format before any work
    fig, ax, graph, q, times, _ = _base_figure(plan, arm, scene, draw_objects=False)
    contexts, _ = replay(plan, arm, scene)
    from .robot_geometry import body_frames

    stage_of = np.concatenate([np.full(s.t.size, k) for k, s in enumerate(plan.stages)])
    frames = np.unique(np.linspace(0, len(q) - 1, min(max_frames, len(q))).astype(int))
    drawing = ArmDrawing(ax, arm)
    cursor = graph.axvline(times[0], color="k", lw=0.8)
    carried_artists: list = []
    world_artists: list = []
    shown_stage = [-1]

    def draw(i):
        drawing.update(q[i])
        cursor.set_xdata([times[i], times[i]])
        if stage_of[i] != shown_stage[0]:  # the world as it is during this stage
            for artist in world_artists:
                artist.remove()
            world_artists.clear()
            for obj in contexts[stage_of[i]].objects:
                world_artists.extend(_draw_object(ax, obj))
            shown_stage[0] = stage_of[i]
        for artist in carried_artists:
            artist.remove()
        carried_artists.clear()
        attachment = contexts[stage_of[i]].attachment
        if attachment is not None:
            link5 = body_frames(arm, q[i], 0.0).frames["link5"]
            carried_artists.extend(_draw_object(ax, attachment.obj,
                                                link5 @ attachment.T_link5_object, alpha=0.8))
        return []

    return save_animation(fig, draw, frames, out, fps)

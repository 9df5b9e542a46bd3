"""`tenaci-opt show`: the scene, the arm and the tool path of a plan, with clearance over
time; a PNG still or a GIF/MP4 animation (matplotlib, Agg)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.atomic_io import OutputError
from ..plans.plan import Plan
from ..robot.arm import Arm
from ..verify.clearance_check import clearance_with_series
from ..world.replay import replay
from ..world.scene import Scene
from .arm_plots import (
    ArmDrawing,
    animation_writer,
    new_3d_axes,
    plt,
    save_animation,
    save_figure,
)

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


def _draw_path(ax, plan: Plan, arm: Arm, scene: Scene | None) -> np.ndarray:
    """The scene (if given) and the TCP path coloured by stage; returns the joint samples."""
    if scene is not None:
        for obj in scene.objects:
            _draw_object(ax, obj)
    _, stage_of = _timeline(plan)
    q = np.concatenate([s.q for s in plan.stages])
    tcp = arm.fk(q)[:, :3, 3]
    colours = plt.cm.viridis(np.linspace(0, 1, len(plan.stages)))
    for k in range(len(plan.stages)):
        ax.plot(*tcp[stage_of == k].T, ".-", ms=2, lw=0.8, color=colours[k])
    verdict = "PASSED" if plan.verification.passed else "FAILED"
    ax.set_title(f"{plan.planner}: {plan.duration:.2f} s, verification {verdict}")
    return q


def _draw_clearance(graph, plan: Plan, arm: Arm, scene: Scene, colour: str) -> np.ndarray:
    _, series = clearance_with_series(plan, arm, scene, continuous=False)
    times, _ = _timeline(plan)
    clearance = np.concatenate(series.distances)
    graph.plot(times, clearance * 1000, lw=1.2, color=colour, label=f"{plan.planner}")
    graph.fill_between(times, clearance * 1000, 0, where=clearance < 0, color="tab:red",
                       alpha=0.3)
    return times


def _base_figure(plans: list[Plan], arm: Arm, scene: Scene, draw_objects: bool = True):
    """One 3D panel per plan and a shared clearance-over-time graph."""
    fig = plt.figure(figsize=(6.5 * (len(plans) + 1), 6))
    axes, samples, times = [], [], []
    for i, plan in enumerate(plans):
        ax = new_3d_axes(fig, 100 + 10 * (len(plans) + 1) + i + 1, limits=LIMITS)
        ax.view_init(elev=28, azim=-60)
        samples.append(_draw_path(ax, plan, arm, scene if draw_objects else None))
        axes.append(ax)
    fig.subplots_adjust(wspace=0.35)
    graph = fig.add_subplot(1, len(plans) + 1, len(plans) + 1)
    for plan, colour in zip(plans, ("tab:blue", "tab:green"), strict=False):
        times.append(_draw_clearance(graph, plan, arm, scene, colour))
    graph.axhline(0, color="tab:red", lw=1)
    graph.set_xlabel("time (s), stages back to back")
    graph.set_ylabel("clearance (mm, capped at 30; red: contact)")
    graph.set_title("closest approach of the arm, fingers and carried object")
    graph.legend(loc="lower right", fontsize=8)
    graph.grid(alpha=0.3)
    return fig, axes, graph, samples, times


def show_plan(plan: Plan, arm: Arm, scene: Scene, out: str | Path,
              max_frames: int = 300, other: Plan | None = None) -> Path:
    """A PNG of the plan (beside `other`, if given, for comparison), or an animation."""
    out = Path(out)
    if out.suffix.lower() in (".gif", ".mp4"):
        if other is not None:
            raise OutputError(f"{out}: two plans are compared in a still; use .png")
        return animate_plan(plan, arm, scene, out, max_frames=max_frames)
    if out.suffix.lower() != ".png":
        raise OutputError(f"{out}: unknown picture format {out.suffix!r}; allowed: .png, .gif, "
                          ".mp4")
    plans = [plan] if other is None else [plan, other]
    fig, axes, _, samples, _ = _base_figure(plans, arm, scene)
    for ax, q in zip(axes, samples, strict=True):
        ArmDrawing(ax, arm).update(q[0])
    return save_figure(fig, out)


def animate_plan(plan: Plan, arm: Arm, scene: Scene, out: Path, fps: int = 20,
                 max_frames: int = 400) -> Path:
    animation_writer(out, fps)  # refuse a bad format before any work
    fig, axes, graph, samples, times = _base_figure([plan], arm, scene, draw_objects=False)
    ax, q, times = axes[0], samples[0], times[0]
    contexts = replay(plan, arm, scene).contexts
    from ..robot.collision_bodies import body_frames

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

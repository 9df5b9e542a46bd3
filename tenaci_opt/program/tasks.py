"""Task programs: a task file becomes actions, and the actions become one waypoint list.

The high-level programs follow docs/baseline.md: 2a moves each cube; 2b rotates each cube in place
until red is up; 2c stacks every cube at the first finish with red facing away. Beyond the
reference, any start and goal red face is planned by a breadth-first search over the two
rotation actions (fewest rotations first), rotating in place and making the last rotation the
move to the finish.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..core.errors import TenaciError, UnreachableError
from ..plans.waypoint import Waypoint
from ..robot.arm import HOME_POSE, Arm
from ..world.scene import Scene, load_scene, make_cube, make_holder, validate_layout
from ..world.world_state import WorldState
from .action import Action, ProgramContext
from .breakfast import breakfast_program
from .calibration_actions import VisitPoses
from .cube_actions import MoveCube, RotateCube, Site, avoidance_bounces
from .draw_actions import DrawStrokes, PickPen
from .faces import rotations_between
from .goals import GOAL_FACE
from .lettering import sheet_text_strokes
from .params import BaselineParams
from .strokes import stroke_points
from .task_file import Task, TaskFileError


@dataclass(frozen=True, eq=False)
class Program:
    """A task's actions and their waypoints (start pose first), with the world before and
    after."""

    task: Task
    actions: tuple[Action, ...]
    waypoints: tuple[Waypoint, ...]
    initial: WorldState
    final: WorldState


def task_scene(task: Task) -> Scene:
    """The task's scene with its cubes (and their holders) added, validated."""
    scene = load_scene(task.scene_path)
    objects = list(scene.objects)
    blame = {}
    holder_sites: list[tuple[float, float]] = []

    def add_holder(xy, name, field):
        if any(abs(xy[0] - x) < 1e-6 and abs(xy[1] - y) < 1e-6 for x, y in holder_sites):
            return
        holder_sites.append(tuple(xy))
        objects.append(make_holder(name, xy[0], xy[1], scene.holder))
        blame[name] = (task.path, field)

    for cube in task.cubes:
        if scene.auto_holders:
            add_holder(cube.start, f"holder at {cube.name} start", f"{cube.field}.start")
        objects.append(make_cube(cube.name, *cube.start, scene.holder.floor if scene.auto_holders
                                 else 0.0, cube.red))
        blame[cube.name] = (task.path, f"{cube.field}.start")
    for cube in task.cubes:
        if cube.finish is not None and scene.auto_holders and (task.kind != "stack" or
                                                               cube is task.cubes[0]):
            add_holder(cube.finish, f"holder at {cube.name} finish", f"{cube.field}.finish")
    with_cubes = scene.with_objects(objects)
    validate_layout(with_cubes, blame)
    return with_cubes


def _cube_actions(task: Task, params: BaselineParams) -> list[Action]:
    actions: list[Action] = []
    stack_place = task.cubes[0].finish if task.kind == "stack" else None
    for level, cube in enumerate(task.cubes):
        if stack_place is not None:
            finish = Site(*stack_place, level * params.stack_rise)
        else:
            finish = Site(*(cube.finish or cube.start))
        goal = cube.goal or GOAL_FACE.get(task.kind, cube.red)
        rotations = rotations_between(cube.red, goal)
        if not rotations:
            actions.append(MoveCube(cube.name, finish))
            continue
        in_place = Site(*cube.start)
        for k, rotation in enumerate(rotations):
            last = k == len(rotations) - 1
            actions.append(RotateCube(cube.name, rotation, finish if last else in_place))
    return actions


def build_program(task: Task, arm: Arm, params: BaselineParams | None = None) -> Program:
    """Actions and waypoints for a task; UnreachableError / TaskFileError when impossible."""
    params = params or BaselineParams(avoidance_bounce=task.avoidance_bounce)
    scene = task_scene(task)
    world = WorldState.initial(scene)
    if task.kind in ("move", "rotate", "stack"):
        actions = _cube_actions(task, params)
    elif task.kind == "draw":
        if task.strokes and scene.sheet is not None:
            for k, stroke in enumerate(task.strokes):
                outside = ~scene.sheet.contains(stroke_points(stroke, params.arc_step))
                if outside.any():
                    raise TaskFileError(task.path, f"strokes[{k}]",
                                        "leaves the drawing sheet "
                                        f"(x {list(scene.sheet.x)}, y {list(scene.sheet.y)})")
        strokes = task.strokes or tuple(sheet_text_strokes(task.text, scene.sheet))
        actions = [PickPen(), DrawStrokes(strokes)]
    elif task.kind == "calibrate":
        actions = [VisitPoses(task.poses)]
    else:
        actions = breakfast_program(task, scene)
    ctx = ProgramContext(arm, params)
    initial = world
    waypoints: list[Waypoint] = []
    for action in actions:
        try:
            produced, world = action.plan(ctx, world)
        except UnreachableError:
            raise  # names the waypoint or cube already
        except TenaciError as exc:
            raise TaskFileError(task.path, None, str(exc)) from None
        waypoints.extend(produced)
    if params.avoidance_bounce:
        waypoints = avoidance_bounces(ctx, waypoints)
    start = Waypoint.at(HOME_POSE, arm.gripper.opening("open"), name="start")
    return Program(task, tuple(actions), (start, *waypoints), initial, world)

"""Task 4, tenaci-opt's breakfast: pour coffee and tea from pots carried by cube adaptors,
serve the toast onto the plate, then write a message with the pen in lines and arcs.

The scene (scenes/kitchen.toml) names the props used here.
"""

from __future__ import annotations

from ..core.errors import InvalidInputError
from ..world.scene import Scene
from .action import Action
from .draw_actions import DrawStrokes, PickPen
from .lettering import sheet_text_strokes
from .tool_actions import PickObject, PlaceObject, Pour

POUR_CLEARANCE = 0.02  # between the pot's bottom and the cup's rim while pouring
CARRY_RISE = 0.03


def breakfast_program(task, scene: Scene) -> list[Action]:
    names = set(scene.names())
    needed = {"coffee_pot", "coffee_cup", "tea_pot", "tea_cup", "toast", "plate", "pen"}
    if missing := sorted(needed - names):
        raise InvalidInputError(f"the breakfast scene needs the objects {missing}")
    if scene.sheet is None:
        raise InvalidInputError("the breakfast scene needs a [sheet] to write on")

    def top(name: str) -> float:
        return float(scene.object(name).aabb()[1][2])

    actions: list[Action] = []
    for pot, cup in (("coffee_pot", "coffee_cup"), ("tea_pot", "tea_cup")):
        pot_obj, cup_obj = scene.object(pot), scene.object(cup)
        x, y = (float(v) for v in pot_obj.position[:2])
        cx, cy = (float(v) for v in cup_obj.position[:2])
        pour_z = top(cup) + POUR_CLEARANCE + pot_obj.grip_height
        actions += [
            PickObject(pot, lift=pour_z - (pot_obj.position[2] + pot_obj.grip_height)),
            Pour(pot, cx, cy, pour_z),
            PlaceObject(pot, x, y, carry_z=pour_z),
        ]
    toast = scene.object("toast")
    px, py = (float(v) for v in scene.object("plate").position[:2])
    carry_z = max(top("toast"), top("plate")) + toast.grip_height + CARRY_RISE
    actions += [PickObject("toast", lift=carry_z - toast.grip_height - toast.position[2]),
                PlaceObject("toast", px, py, carry_z=carry_z)]
    actions += [PickPen(), DrawStrokes(tuple(sheet_text_strokes(task.text, scene.sheet)),
                                       label="message")]
    return actions

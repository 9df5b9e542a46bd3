"""Loading the official ROBOTIS STL meshes from a folder the user names.

People with a ROBOTIS install have them (open_manipulator_x_description/meshes). The meshes
are in millimetres in each link's frame; this returns them in metres, in the frames of
`tenaci_opt.robot.collision_bodies` (link2's mesh is drawn 19 mm above its frame).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.errors import ConfigFileError
from ..core.shapes import translation

MESH_FILES = {
    "link2": ("link2.stl", translation(0.0, 0.0, 0.019)),
    "link3": ("link3.stl", np.eye(4)),
    "link4": ("link4.stl", np.eye(4)),
    "link5": ("link5.stl", np.eye(4)),
    "finger_left": ("gripper_left_palm.stl", np.eye(4)),
    "finger_right": ("gripper_right_palm.stl", np.eye(4)),
}


class MeshFolderError(ConfigFileError):
    """The mesh folder or one of its files is missing or unreadable."""


def load_robotis_meshes(folder: str | Path) -> dict:
    """body name -> trimesh.Trimesh in metres, in that body's frame."""
    import trimesh

    folder = Path(folder)
    if not folder.is_dir():
        raise MeshFolderError(folder, None, "not a folder")
    meshes = {}
    for body, (file_name, placement) in MESH_FILES.items():
        path = folder / file_name
        try:
            mesh = trimesh.load(path, force="mesh")
        except (OSError, ValueError) as exc:
            raise MeshFolderError(path, None, f"cannot load the mesh ({exc})") from None
        mesh.apply_scale(0.001)
        mesh.apply_transform(placement)
        meshes[body] = mesh
    return meshes

"""The configuration gallery (the paper's Fig. 9): each object with its imagined receiving
hands (left and right) and the selected 2FG7 grasp, rendered with Drake's VTK renderer."""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.geometry import (
    ClippingRange,
    ColorRenderCamera,
    MakeRenderEngineVtk,
    RenderCameraCore,
    RenderEngineVtkParams,
)
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import CameraInfo

from handover.diagrams.scenario import look_at
from handover.grasping.antipodal import GripperGeometry
from handover.hand import get_hand_model
from handover.imagery.prior import prior_imagined_hand
from handover.meshio import obj_text
from handover.modelgen import gripper_2fg7
from handover.modelgen.receiver_hand import SKIN_COLOR
from handover.objects import OBJECT_IDS, load_object
from handover.paths import make_parser, models_dir
from handover.planning.handover_grasp import select_handover_grasp
from handover.types import FingerMounting, GraspSelection, ImaginedHand

_X_WO_TABLE = np.array([[1, 0, 0, 0.45], [0, 1, 0, -0.15], [0, 0, 1, 0], [0, 0, 0, 1.0]])


@dataclass(frozen=True)
class GalleryEntry:
    object_id: str
    side: str
    mounting: str
    selection: GraspSelection
    imagined: ImaginedHand


def configuration(object_id: str, side: str) -> GalleryEntry:
    """The imagined hand and the selected grasp (the first mounting that has one)."""
    obj = load_object(object_id)
    imagined = prior_imagined_hand(obj, side)
    selection = None
    for mounting in FingerMounting:
        result = select_handover_grasp(obj, imagined, imagined.frame_O, mounting, _X_WO_TABLE, check_reach=False)
        selection = result.selection
        if selection.feasible:
            return GalleryEntry(object_id, side, mounting.value, selection, imagined)
    return GalleryEntry(object_id, side, "none", selection, imagined)


def render_entry(entry: GalleryEntry, width: int = 480, height: int = 360) -> np.ndarray:
    """An RGB image (H, W, 3) of the object, its imagined hand and the selected gripper."""
    obj = load_object(entry.object_id)
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.0), builder)
    parser = make_parser(plant)
    o = parser.AddModels(str(obj.sdf_path))[0]
    plant.WeldFrames(plant.world_frame(), plant.get_body(plant.GetBodyIndices(o)[0]).body_frame())
    with tempfile.TemporaryDirectory() as tmp:
        hand_obj = Path(tmp) / "hand.obj"
        hand_obj.write_text(obj_text(entry.imagined.vertices_O_m, np.asarray(get_hand_model(entry.side).faces)))
        from pydrake.geometry import Mesh

        rgba = np.array([float(c) for c in SKIN_COLOR.split()])
        plant.RegisterVisualGeometry(plant.world_body(), RigidTransform(), Mesh(str(hand_obj)), "imagined_hand", rgba)
        gripper_model = None
        if entry.selection is not None and entry.selection.feasible:
            gripper_model = parser.AddModels(str(gripper_2fg7.urdf_path(models_dir(), entry.mounting)))[0]
            X_OG = entry.selection.grasp.X_OG
            X_G_base = RigidTransform([0.0, 0.0, -gripper_2fg7.TCP_OFFSET_M])  # tcp -> gripper_base
            plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("gripper_base", gripper_model), RigidTransform(X_OG) @ X_G_base)
        plant.Finalize()
        scene_graph.AddRenderer("vtk", MakeRenderEngineVtk(RenderEngineVtkParams()))
        diagram = builder.Build()
        context = diagram.CreateDefaultContext()
        if gripper_model is not None:
            travel = (GripperGeometry.for_mounting(entry.mounting).max_width_m - entry.selection.grasp.width_m) / 2
            plant.SetPositions(plant.GetMyMutableContextFromRoot(context), gripper_model, [travel, travel])
        query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(context))
        centre = obj.mesh.bounds.mean(axis=0)
        size = float(np.max(obj.extents_m))
        eye = centre + np.array([0.9, -1.1, 0.9]) * max(size, 0.12) * 1.45
        camera = ColorRenderCamera(
            RenderCameraCore("vtk", CameraInfo(width, height, np.radians(40)), ClippingRange(0.01, 10.0), RigidTransform()),
            False,
        )
        image = query.RenderColorImage(camera, scene_graph.world_frame_id(), look_at(eye, centre).GetDeterministicValue())
        return np.array(image.data[:, :, :3])


def write_gallery(out_dir: Path, object_ids=OBJECT_IDS, sides=("left", "right"), progress=print) -> list[Path]:
    """One PNG per object and side, and `gallery.png` with all of them in a grid."""
    import cv2

    out_dir.mkdir(parents=True, exist_ok=True)
    written, tiles = [], []
    for object_id in object_ids:
        row = []
        for side in sides:
            entry = configuration(object_id, side)
            image = render_entry(entry)
            label = f"{object_id} / {side} / {entry.mounting}" + ("" if entry.selection.feasible else " (no grasp)")
            cv2.putText(image, label, (8, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (20, 20, 20), 1, cv2.LINE_AA)
            path = out_dir / f"{object_id}_{side}.png"
            cv2.imwrite(str(path), cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
            written.append(path)
            row.append(image)
            if progress:
                progress(f"{path}")
        tiles.append(np.hstack(row))
    grid_rows = [np.hstack(tiles[i : i + 2]) if i + 1 < len(tiles) else np.hstack([tiles[i], np.full_like(tiles[i], 255)]) for i in range(0, len(tiles), 2)]
    grid = np.vstack(grid_rows)
    path = out_dir / "gallery.png"
    cv2.imwrite(str(path), cv2.cvtColor(grid, cv2.COLOR_RGB2BGR))
    written.append(path)
    return written

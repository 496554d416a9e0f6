"""The scene's messages: ObjectInfo (no material) and MaterialLabel from a SceneObject."""

from __future__ import annotations

from shape_msgs.msg import Mesh
from std_msgs.msg import Header

from vamat_common import conversions
from vamat_msgs.msg import MaterialLabel, ObjectInfo
from vamat_sensors.core.scene_object import SceneObject


def object_info_msg(scene_object: SceneObject, header: Header, mesh: Mesh | None = None) -> ObjectInfo:
    """Describe an object as every node may see it: identity and mesh, never its material.

    ``mesh``: the object's mesh message when the caller keeps one (it depends only on the object).
    """
    return ObjectInfo(header=header, object_id=scene_object.object_id, name=scene_object.name,
                      category=scene_object.category,
                      mesh=mesh if mesh is not None else conversions.mesh_to_msg(scene_object.mesh),
                      bounding_radius_m=scene_object.bounding_radius_m)


def material_label_msg(scene_object: SceneObject, header: Header) -> MaterialLabel:
    """Return the ground-truth label of an object (only for scene/ground_truth)."""
    return MaterialLabel(header=header, object_id=scene_object.object_id, material=scene_object.material)

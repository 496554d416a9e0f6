"""What a sensor graph test needs of the scene node, asked as any client would."""

from __future__ import annotations

import trimesh

from vamat_common import conversions
from vamat_common.qos import LATCHED
from vamat_msgs.msg import ObjectInfo


def announced_mesh(ros_client, object_id: str, timeout_s: float = 30.0) -> trimesh.Trimesh:
    """Return the mesh announced for ``object_id`` on ``scene/object`` (LoadObject answers without it)."""
    objects = ros_client.subscribe(ObjectInfo, "scene/object", LATCHED)
    ros_client.wait_for(lambda: any(o.object_id == object_id for o in objects), timeout_s,
                        f"scene/object announcing {object_id}")
    return conversions.msg_to_mesh(next(o for o in reversed(objects) if o.object_id == object_id).mesh)

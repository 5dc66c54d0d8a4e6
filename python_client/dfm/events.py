"""Scene events (SubscribeScene): every accepted edit, in revision order."""

from typing import List, Optional

from dfm._stubs import pb
from dfm.scene import Node, Scene, SceneData


class SceneEvent:
    """One event of ``client.events()``.

    ``kind`` is the proto's name: "SNAPSHOT" (always first), "NODE_ADDED",
    "NODE_DELETED", "PARAMS_CHANGED", "NODE_RENAMED", "NODE_MOVED",
    "RENDER_SETTINGS_CHANGED", "SCENE_REPLACED", "COMPILE_FAILED" or "SHADER_CHANGED".
    ``revision`` is the revision the edit produced; ``nodes`` the affected :class:`dfm.Node` handles, each
    with its ``snapshot`` as of the event (NODE_ADDED: the new node, then its parent);
    ``removed_ids``; ``scene`` (:class:`dfm.SceneData` for SNAPSHOT and SCENE_REPLACED,
    render settings only for RENDER_SETTINGS_CHANGED, else None); ``label`` ("Add Sphere
    1"); ``origin_viewer``; ``message`` (the compiler log of COMPILE_FAILED; what changed,
    and why, for SHADER_CHANGED).
    """

    def __init__(self, scene: Scene, msg: "pb.SceneEvent"):
        self.kind: str = pb.SceneEvent.Kind.Name(msg.kind)
        self.revision: int = msg.revision
        self.nodes: List[Node] = [scene._from_proto(n) for n in msg.nodes]
        self.removed_ids: List[int] = list(msg.removed_ids)
        self.scene: Optional[SceneData] = (scene._scene_data(msg.scene)
                                           if msg.HasField("scene") else None)
        self.label: str = msg.label
        self.origin_viewer: int = msg.origin_viewer
        self.message: str = msg.message

    def __repr__(self) -> str:
        extra = f" {self.label!r}" if self.label else ""
        return f"<dfm.SceneEvent {self.kind} rev {self.revision}{extra}>"

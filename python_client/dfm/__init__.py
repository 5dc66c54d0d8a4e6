"""dfm — the Python client of dfm-server, the distance field modeler.

>>> import dfm
>>> with dfm.connect("127.0.0.1:50051") as client:
...     ball = client.scene.sphere(radius=1.5)
...     client.distance([[6, 1, 0]])          # array([4.5828], dtype=float32)
...     image = client.render(320, 240, dfm.Camera(eye=(0, 2, 6), target=(0, 0, 0)))

See python_client/README.md for the whole API.
"""

from dfm.analysis import Slice
from dfm.camera import Camera
from dfm.catalogue import Catalogue, KindInfo, ParamInfo
from dfm.client import (DEFAULT_ADDRESS, MAX_POINTS_PER_REQUEST, Client, PickResult,
                        connect)
from dfm.errors import (Aborted, AlreadyExists, Cancelled, DataLoss, DeadlineExceeded,
                        DfmError, FailedPrecondition, Internal, InvalidArgument, NotFound,
                        OutOfRange, PermissionDenied, ResourceExhausted, Unauthenticated,
                        Unavailable, Unimplemented, Unknown)
from dfm.events import SceneEvent
from dfm._stream import Stream
from dfm.meshes import ImportResult, MeshReport
from dfm.shader import CustomShaderResult, ShaderCompileError, ShaderDiagnostic, ShaderInfo
from dfm.scene import (BACKGROUND_MODES, MAPPINGS, MATERIAL_TYPES, AssetInfo, Node, NodeSnapshot,
                       Scene, SceneData)
from dfm.viewer import Frame, Viewer, ViewerState

__version__ = "0.1.0"

__all__ = [
    "connect", "Client", "Camera", "Node", "NodeSnapshot", "Scene", "SceneData",
    "Viewer", "ViewerState", "Frame", "Slice", "ShaderInfo", "ShaderDiagnostic",
    "ShaderCompileError", "CustomShaderResult", "MeshReport", "ImportResult", "SceneEvent", "Stream", "PickResult",
    "Catalogue", "KindInfo", "ParamInfo", "DEFAULT_ADDRESS", "MAX_POINTS_PER_REQUEST",
    "AssetInfo", "MATERIAL_TYPES", "MAPPINGS", "BACKGROUND_MODES",
    "DfmError", "Cancelled", "Unknown", "InvalidArgument", "DeadlineExceeded", "NotFound",
    "AlreadyExists", "PermissionDenied", "ResourceExhausted", "FailedPrecondition",
    "Aborted", "OutOfRange", "Unimplemented", "Internal", "Unavailable", "DataLoss",
    "Unauthenticated",
]

"""Meshes in and out (thesis §5.11): mesh import into distance grids, mesh and .df export.

Both run as server jobs that stream their progress; ``progress(fraction, stage)`` is called
with each update, and returning False from it cancels the job (:class:`dfm.Cancelled`).
"""

import os
from dataclasses import dataclass
from typing import Callable, Optional, Sequence

import grpc
import numpy as np

from dfm._stubs import pb
from dfm._transport import DEFAULT_TIMEOUT, Transport
from dfm.errors import Cancelled, from_rpc_error
from dfm.scene import Scene

CHUNK_BYTES = 4 << 20  # the server's largest upload chunk

_FORMATS = {"off": pb.ExportMeshRequest.FORMAT_OFF, "ply": pb.ExportMeshRequest.FORMAT_PLY,
            "obj": pb.ExportMeshRequest.FORMAT_OBJ, "stl": pb.ExportMeshRequest.FORMAT_STL,
            "ply_ascii": pb.ExportMeshRequest.FORMAT_PLY_ASCII,
            "stl_ascii": pb.ExportMeshRequest.FORMAT_STL_ASCII,
            "df": pb.ExportMeshRequest.FORMAT_DF}
_MODES = {"delaunay": pb.ExportMeshRequest.DELAUNAY, "preview": pb.ExportMeshRequest.PREVIEW}

Progress = Optional[Callable[[float, str], Optional[bool]]]


@dataclass
class MeshReport:
    """The quality report of an export: ``vertices``, ``faces``, ``components``,
    ``closed``, ``manifold``, ``oriented``, ``self_intersecting``, ``max_vertex_error`` and
    ``max_face_center_error`` (largest |distance| of the field at vertices and face
    centres), ``volume``, ``seconds``, and ``path``/``bytes`` of the file written."""
    vertices: int
    faces: int
    components: int
    closed: bool
    manifold: bool
    oriented: bool
    self_intersecting: bool
    max_vertex_error: float
    max_face_center_error: float
    volume: float
    seconds: float
    path: str = ""
    bytes: int = 0
    grid_size: tuple = ()


@dataclass
class ImportResult:
    """What an import made: ``node`` (the distance_grid :class:`dfm.Node`), ``asset_id``,
    ``grid_size`` (samples along x, y, z), ``grid_bytes`` (its memory), ``seconds``."""
    node: object
    asset_id: int
    grid_size: tuple
    grid_bytes: int
    seconds: float
    revision: int


def _run_job(transport: Transport, method: str, request, progress: Progress,
             timeout: Optional[float]):
    call = transport.stream(method, request, timeout)
    done, chunks = None, []
    try:
        for update in call:
            if update.done:
                if done is None:
                    done = update
                else:
                    chunks.append(update.data)
                continue
            if progress is not None and progress(update.progress, update.stage) is False:
                call.cancel()
                raise Cancelled(grpc.StatusCode.CANCELLED, "cancelled by the progress callback")
    except grpc.RpcError as e:
        if e.code() == grpc.StatusCode.CANCELLED and progress is not None:
            raise Cancelled(grpc.StatusCode.CANCELLED, "job cancelled") from None
        raise from_rpc_error(e) from None
    if done is None:
        raise Cancelled(grpc.StatusCode.CANCELLED, "the job ended without a result")
    if progress is not None:
        progress(1.0, "done")
    return done, b"".join(chunks)


def upload(transport: Transport, path: str) -> str:
    """Uploads a file; returns the upload id. One client stream (UploadStream): if this
    process dies or the call is cancelled half way, the server frees what it received at
    once. A server without the stream gets BeginUpload and chunks."""
    size = os.path.getsize(path)
    name = os.path.basename(path)

    def chunks():
        with open(path, "rb") as f:
            first = True
            while True:
                data = f.read(CHUNK_BYTES)
                if not data and not first:
                    return
                if first:
                    yield pb.UploadStreamRequest(file_name=name, total_bytes=size, data=data)
                    first = False
                else:
                    yield pb.UploadStreamRequest(data=data)

    transport.check_open()
    # As long as a chunked upload would take at 100 MB/s, and the usual call deadline.
    timeout = transport.deadline(DEFAULT_TIMEOUT)
    if timeout is not None:
        timeout += 10.0 * size / 100e6
    try:
        return transport.stub.UploadStream(chunks(), timeout=timeout,
                                           metadata=transport.metadata).upload_id
    except grpc.RpcError as e:
        if not (e.code() == grpc.StatusCode.UNIMPLEMENTED and not e.details()):
            raise from_rpc_error(e) from None
    up = transport.call("BeginUpload", pb.BeginUploadRequest(file_name=name, total_bytes=size))
    with open(path, "rb") as f:
        offset = 0
        while True:
            data = f.read(CHUNK_BYTES)
            if not data:
                break
            transport.call("UploadChunk", pb.UploadChunkRequest(upload_id=up.upload_id,
                                                                offset=offset, data=data))
            offset += len(data)
    return up.upload_id


def import_mesh(transport: Transport, scene: Scene, path: str, resolution: int = 128,
                margin: float = 0.1, name: Optional[str] = None, parent=None,
                progress: Progress = None, timeout: Optional[float] = None,
                fit: Optional[float] = None, scale: Optional[float] = None) -> ImportResult:
    if fit is not None and scale is not None:
        raise ValueError("give fit or scale, not both: fit sets the largest side's length, "
                         "scale multiplies the file's coordinates")
    for label, value in (("fit", fit), ("scale", scale)):
        if value is not None and not (isinstance(value, (int, float)) and 1e-4 <= value <= 1e4):
            raise ValueError(f"{label} must be a number in [1e-4, 1e4], got {value!r}")
    upload_id = upload(transport, path)
    parent_id = 0 if parent is None else int(getattr(parent, "id", parent))
    request = pb.ImportMeshRequest(upload_id=upload_id, resolution=int(resolution),
                                   margin=float(margin), name=name or "", parent=parent_id,
                                   fit=float(fit or 0.0), scale=float(scale or 0.0))
    done, _ = _run_job(transport, "ImportMesh", request, progress, timeout)
    return ImportResult(scene.node(done.node_id), done.asset_id, tuple(done.grid_size),
                        done.grid_bytes, done.report.seconds, done.revision)


def export_mesh(transport: Transport, path: str, bounds: Sequence[Sequence[float]],
                format: Optional[str] = None, mode: str = "delaunay", facet_angle: float = 30.0,
                facet_size: float = 0.0, facet_distance: float = 0.0,
                preview_resolution: int = 128, samples_per_unit: int = 32, node=None,
                progress: Progress = None, timeout: Optional[float] = None) -> MeshReport:
    lo, hi = (np.asarray(b, dtype=float).reshape(3) for b in bounds)
    if format is None:
        format = os.path.splitext(path)[1].lstrip(".").lower()
    if format not in _FORMATS:
        raise ValueError(f"unknown format {format!r}; known: {sorted(_FORMATS)}")
    if mode not in _MODES:
        raise ValueError(f"unknown mode {mode!r}; known: delaunay, preview")
    request = pb.ExportMeshRequest(
        box_min=pb.Vec3(x=lo[0], y=lo[1], z=lo[2]), box_max=pb.Vec3(x=hi[0], y=hi[1], z=hi[2]),
        format=_FORMATS[format], mode=_MODES[mode], facet_angle=float(facet_angle),
        facet_size=float(facet_size), facet_distance=float(facet_distance),
        preview_resolution=int(preview_resolution), samples_per_unit=int(samples_per_unit),
        node_id=0 if node is None else int(getattr(node, "id", node)))
    done, data = _run_job(transport, "ExportMesh", request, progress, timeout)
    with open(path, "wb") as f:
        f.write(data)
    r = done.report
    return MeshReport(r.vertices, r.faces, r.components, r.closed, r.manifold, r.oriented,
                      r.self_intersecting, r.max_vertex_error, r.max_face_center_error,
                      r.volume, r.seconds, str(path), len(data), tuple(done.grid_size))

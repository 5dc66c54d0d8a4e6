"""The connection to a dfm-server: :func:`connect` and :class:`Client`.

The client puts the package together: a :class:`dfm._transport.Transport` (channel,
stub, token, error mapping) that every other module talks through, the scene, viewers,
events, slices, shaders and mesh jobs on top of it. Nothing else in the package imports
this module.
"""

import collections
import os
from typing import Optional, Tuple

import grpc
import numpy as np

from dfm._stream import Stream
from dfm._stubs import pb
from dfm._transport import DEFAULT_TIMEOUT, Transport
from dfm.analysis import Slice, slice_request
from dfm.camera import Camera, camera_proto
from dfm.catalogue import Catalogue
from dfm.errors import from_rpc_error
from dfm.events import SceneEvent
from dfm.meshes import ImportResult, MeshReport, export_mesh, import_mesh
from dfm.scene import Node, Scene, scene_class
from dfm.shader import (CustomShaderResult, ShaderCompileError, ShaderInfo,
                        diagnostics_from_proto)
from dfm.viewer import (Frame, PickResult, Viewer, _enum, _LAYOUTS, _pixel, encoding_value,
                        overlays_proto, pick, quality_proto, view_modes_value)

DEFAULT_ADDRESS = "127.0.0.1:50051"

#: The most points one QueryDistance request may hold (dfm.proto).
MAX_POINTS_PER_REQUEST = 1_048_576
#: Points per request the client sends (768 KiB of float32): larger queries are split into
#: requests of this many points, a few of them in flight at once, so that the server
#: evaluates one while the next travels.
POINTS_PER_CHUNK = 65_536
#: Requests of one query in flight at once.
CHUNKS_IN_FLIGHT = 3
#: Bytes per message of a scene file on its way to or from the server.
FILE_CHUNK_BYTES = 1 << 20


class _Group:
    """``with client.group(label)``. The server's groups do not nest (a new group ends the
    previous one), so a group inside another of the same client joins the outer one."""

    def __init__(self, client: "Client", label: str):
        self._client = client
        self._label = label

    def __enter__(self) -> "_Group":
        if self._client._group_depth == 0:
            self._client.begin_group(self._label)
        self._client._group_depth += 1
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self._client._group_depth -= 1
        if self._client._group_depth:
            return
        try:
            self._client.end_group()
        except Exception:
            if exc_type is None:
                raise  # otherwise keep the original exception


class Client:
    """A connection to dfm-server (use :func:`connect`).

    ``scene`` is the shared scene; the other methods query, render, pick, save and load,
    undo and redo, open viewers and subscribe to scene events. Server errors raise
    :class:`dfm.DfmError` subclasses. ``timeout`` is the deadline of each unary call in
    seconds (None: none); it may be changed at any time.
    """

    def __init__(self, address: str = DEFAULT_ADDRESS, token: Optional[str] = None,
                 timeout: Optional[float] = 10.0, ca_cert=None):
        self.address = address
        self._group_depth = 0
        self._transport = Transport(address, token, timeout, ca_cert)
        try:
            # QueryDistance travels as raw bytes: numpy packs and unpacks the arrays, and
            # the messages are put together here, so a million points cost two copies
            # instead of protobuf's per-element conversion (~0.3 s per million points).
            self._query_distance_raw = self._transport.raw_unary("/dfm.v1.Modeler/QueryDistance")
            self._catalogue = Catalogue(self._call("GetCatalogue", pb.GetCatalogueRequest()))
        except BaseException:
            self._transport.close()
            raise
        self.scene: Scene = scene_class(self._catalogue.values())(
            self._transport, self._catalogue, self.group)
        self._packed_distances = True  # False once a server turns out not to know them

    @property
    def timeout(self) -> Optional[float]:
        """The deadline of each unary call in seconds (None: none)."""
        return self._transport.timeout

    @timeout.setter
    def timeout(self, value: Optional[float]) -> None:
        self._transport.timeout = value

    @property
    def _closed(self) -> bool:
        return self._transport.closed

    # -- plumbing --
    def _call(self, method: str, request, timeout=DEFAULT_TIMEOUT):
        return self._transport.call(method, request, timeout)

    # -- lifetime --
    def close(self) -> None:
        """Closes the channel (streams and viewers of this client end)."""
        self._transport.close()

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"<dfm.Client {self.address}{' closed' if self._closed else ''}>"

    # -- catalogue and server --
    def catalogue(self) -> Catalogue:
        """The node catalogue (fetched at connect): kind name → :class:`dfm.KindInfo`,
        with ``.render_settings``."""
        return self._catalogue

    def info(self) -> dict:
        """GetServerInfo as a dict: version, gl_renderer, backend, software,
        viewer_count, frame_stream_count, scene_subscriber_count, program_generation,
        scene_revision, frames_rendered, last_compile_error, last_compile_ms, the GPU and
        asset memory (grid_gpu_bytes, asset_bytes, grid_count, image_gpu_bytes,
        image_count) and the server's memory: process_rss_bytes,
        process_peak_rss_bytes, node_count, max_nodes, param_slots, max_param_slots (0: no
        cap), program_bytes, history_bytes (the undo history) and event_log_bytes (scene
        events kept for late subscribers); the stills' counters; evaluation (the serving
        program: "straight-line" or "templates"), programs_prepared and preparing (the
        compiles done off the render thread)."""
        msg = self._call("GetServerInfo", pb.GetServerInfoRequest())
        return {f.name: getattr(msg, f.name) for f in msg.DESCRIPTOR.fields}

    # -- distance queries --
    def distance(self, points) -> np.ndarray:
        """The scene's signed distance at each of ``points`` ((N, 3) array-like of finite
        numbers; float64 is converted to float32), as an (N,) float32 array (the CPU
        evaluator, the same functions the renderer runs). A NaN or infinite coordinate
        raises :class:`dfm.InvalidArgument`."""
        return self._query(points, want_ids=False)[0]

    def distance_and_nodes(self, points) -> Tuple[np.ndarray, np.ndarray]:
        """Distances ((N,) float32) and the id of the nearest object at each point ((N,)
        uint32, 0 = none; the object a pick would select)."""
        return self._query(points, want_ids=True)

    def _query(self, points, want_ids: bool):
        pts = _points_array(points)
        n = pts.shape[0]
        distances = np.empty(n, np.float32)
        ids = np.zeros(n, np.uint32) if want_ids else None
        self._transport.check_open()
        chunk = max(1, min(POINTS_PER_CHUNK, MAX_POINTS_PER_REQUEST))
        timeout = self._transport.deadline()
        in_flight = collections.deque()

        def collect():
            start, part, packed, future = in_flight.popleft()
            m = part.shape[0]
            try:
                raw = future.result()
            except grpc.RpcError as e:
                raise from_rpc_error(e) from None
            d, i = _unpack_distances(raw)
            if d.shape[0] == 0 and m and packed:
                # A server older than the packed form ignores points_f32 and answers
                # nothing: use the repeated form from now on (ids come with it).
                self._packed_distances = False
                raw = self._query_distance_sync(_pack_points_repeated(part), timeout)
                d, i = _unpack_distances(raw)
            if d.shape[0] != m or (want_ids and i.shape[0] != m):
                raise RuntimeError(f"QueryDistance answered {d.shape[0]} distances and "
                                   f"{i.shape[0]} node ids for {m} points")
            distances[start:start + m] = d
            if want_ids:
                ids[start:start + m] = i

        try:
            for start in range(0, n, chunk):
                part = pts[start:start + chunk]
                packed = self._packed_distances
                request = _pack_points(part, want_ids) if packed else _pack_points_repeated(part)
                try:
                    future = self._query_distance_raw.future(
                        request, timeout=timeout, metadata=self._transport.metadata)
                except grpc.RpcError as e:
                    raise from_rpc_error(e) from None
                in_flight.append((start, part, packed, future))
                if len(in_flight) >= max(1, CHUNKS_IN_FLIGHT):
                    collect()
            while in_flight:
                collect()
        finally:
            for item in in_flight:  # after an error: the rest is not wanted
                item[3].cancel()
        return distances, ids

    def _query_distance_sync(self, request: bytes, timeout) -> bytes:
        try:
            return self._query_distance_raw(request, timeout=timeout,
                                            metadata=self._transport.metadata)
        except grpc.RpcError as e:
            raise from_rpc_error(e) from None

    # -- images --
    def render_frame(self, width: int, height: int, camera: Optional[Camera] = None,
                     encoding: str = "png", jpeg_quality: int = 0,
                     supersample: int = 1) -> Frame:
        """Renders one image (RenderImage) without a viewer and returns the
        :class:`dfm.Frame` ("png", "jpeg" or "raw"). ``camera`` None: the demo camera.
        ``supersample`` 2: 2x2 supersampled anti-aliasing (four times the cost), as
        viewers have it; 1: none."""
        if isinstance(supersample, bool) or supersample not in (1, 2):
            raise ValueError(f"supersample is 1 or 2, got {supersample!r}")
        request = pb.RenderImageRequest(width=_size(width, "width"),
                                        height=_size(height, "height"),
                                        encoding=encoding_value(encoding),
                                        jpeg_quality=int(jpeg_quality),
                                        supersample=int(supersample))
        cam = camera_proto(camera)
        if cam is not None:
            request.camera.CopyFrom(cam)
        return Frame(self._call("RenderImage", request))

    def render(self, width: int, height: int, camera: Optional[Camera] = None,
               supersample: int = 1) -> np.ndarray:
        """Renders the scene and returns an H×W×3 uint8 array (rows top to bottom).
        ``camera`` None: the server's demo camera; ``supersample`` 2: 2x2 supersampled
        anti-aliasing."""
        frame = self.render_frame(width, height, camera, encoding="raw",
                                  supersample=supersample)
        if (frame.width, frame.height) != (width, height):
            raise RuntimeError(f"RenderImage answered {frame.width}x{frame.height} for "
                               f"{width}x{height}")
        return frame.image

    def pick(self, x: int, y: int, width: int = 640, height: int = 480,
             camera: Optional[Camera] = None) -> Optional[Node]:
        """The object under pixel (x, y) ((0, 0) top left) of a ``width`` × ``height``
        image seen by ``camera`` (None: the demo camera), or None for the background."""
        return self.pick_hit(x, y, width, height, camera).node

    def pick_hit(self, x: int, y: int, width: int = 640, height: int = 480,
                 camera: Optional[Camera] = None) -> PickResult:
        """Like :meth:`pick`, with the hit's world position and depth."""
        request = pb.PickRequest(x=_pixel(x, "x"), y=_pixel(y, "y"),
                                 width=_size(width, "width"), height=_size(height, "height"))
        cam = camera_proto(camera)
        if cam is not None:
            request.camera.CopyFrom(cam)
        return pick(self._transport, self.scene, request)

    # -- files --
    # Scene files travel in chunks (SaveSceneStream, LoadSceneStream), so a scene of any
    # size the server holds saves and loads; a server without the streams gets the
    # one-message calls.
    def _save_bytes(self) -> Tuple[bytes, int]:
        """The scene file's bytes and the revision saved."""
        self._transport.check_open()
        call = self._transport.stream("SaveSceneStream", pb.SaveSceneRequest(),
                                      self._transport.deadline(DEFAULT_TIMEOUT))
        parts, revision = [], 0
        try:
            for i, chunk in enumerate(call):
                if i == 0:
                    revision = chunk.revision
                parts.append(chunk.data)
        except grpc.RpcError as e:
            if e.code() == grpc.StatusCode.UNIMPLEMENTED:
                response = self._call("SaveScene", pb.SaveSceneRequest())
                return response.content.encode("utf-8"), response.revision
            raise from_rpc_error(e) from None
        return b"".join(parts), revision

    def _load_bytes(self, content: bytes) -> int:
        self._transport.check_open()
        view = memoryview(content)

        def chunks():
            yield pb.LoadSceneChunk(total_bytes=len(content), data=bytes(view[:FILE_CHUNK_BYTES]))
            for at in range(FILE_CHUNK_BYTES, len(content), FILE_CHUNK_BYTES):
                yield pb.LoadSceneChunk(data=bytes(view[at:at + FILE_CHUNK_BYTES]))

        # A big file takes its time to travel and parse: no shorter deadline than 10 s a
        # hundred MB beyond the transport's own.
        timeout = self._transport.deadline(DEFAULT_TIMEOUT)
        if timeout is not None:
            timeout += 10.0 * len(content) / 100e6
        try:
            return self._transport.stub.LoadSceneStream(
                chunks(), timeout=timeout, metadata=self._transport.metadata).revision
        except grpc.RpcError as e:
            if e.code() == grpc.StatusCode.UNIMPLEMENTED and not e.details():
                return self._call("LoadScene", pb.LoadSceneRequest(
                    content=content.decode("utf-8"))).revision
            raise from_rpc_error(e) from None

    def dumps(self) -> str:
        """The scene as the JSON scene file text (SaveSceneStream)."""
        return self._save_bytes()[0].decode("utf-8")

    def loads(self, content) -> int:
        """Replaces the scene by a scene file's text (str or bytes; LoadSceneStream; one
        undo step). A damaged or unknown file raises InvalidArgument and changes nothing;
        a file the server has no memory for raises ResourceExhausted. Returns the new
        revision."""
        if isinstance(content, str):
            content = content.encode("utf-8")
        return self._load_bytes(bytes(content))

    def save(self, path) -> int:
        """Saves the scene to ``path`` on this machine; returns the revision saved. Only
        the assets some node uses are written."""
        content, revision = self._save_bytes()
        with open(os.fspath(path), "wb") as f:
            f.write(content)
        return revision

    def load(self, path) -> int:
        """Loads the scene file at ``path`` on this machine (see :meth:`loads`)."""
        with open(os.fspath(path), "rb") as f:
            return self._load_bytes(f.read())

    # -- history --
    def undo(self) -> str:
        """Takes back the most recent step (whoever made it); returns its label ("Add
        Sphere 1"). FailedPrecondition when there is nothing to undo."""
        return self._call("Undo", pb.UndoRequest()).label

    def redo(self) -> str:
        """Replays the most recently undone step; returns its label."""
        return self._call("Redo", pb.RedoRequest()).label

    def begin_group(self, label: str) -> int:
        """Starts an undo group: every edit until :meth:`end_group` is one step."""
        return self._call("BeginGroup", pb.BeginGroupRequest(label=str(label))).revision

    def end_group(self) -> int:
        """Ends the undo group."""
        return self._call("EndGroup", pb.EndGroupRequest()).revision

    def group(self, label: str) -> _Group:
        """``with client.group("Drag"):`` — the edits inside are one undo step, labelled
        ``label``. Nested ``group`` blocks join the outermost one."""
        return _Group(self, label)

    # -- viewers and events --
    def open_viewer(self, width: int = 640, height: int = 480, layout: str = "single",
                    name: str = "python", cameras=None, quality: Optional[dict] = None,
                    camera: Optional[Camera] = None, overlays=True,
                    view_mode=None) -> Viewer:
        """Opens a viewer (its own cameras, size, layout, mode and selection).

        ``cameras`` None: Main Perspective, Front, Left, Top; ``camera`` a single camera;
        ``quality`` a dict of ViewerQuality fields (e.g. ``{"encoding": "png"}``);
        ``overlays`` True (grid, axes and manipulators drawn), False (none: frames equal
        :meth:`render`), or a dict such as ``{"grid": False}``; ``view_mode`` "shaded"
        (None: the default), "work_image" or "shadows_ao", or a list, one per layout cell
        (see :meth:`Viewer.update`). Anti-aliasing is ``quality={"supersample": 2}``.
        """
        request = pb.OpenViewerRequest(width=_size(width, "width"),
                                       height=_size(height, "height"), client_name=str(name),
                                       layout=_enum(layout, _LAYOUTS, "layout", "layout_"))
        if camera is not None:
            cameras = [camera] + list(cameras or [])
        if cameras:
            request.cameras.extend(camera_proto(c) for c in cameras)
        q = quality_proto(quality)
        if q is not None:
            request.quality.CopyFrom(q)
        request.overlays.CopyFrom(overlays_proto(overlays))
        if view_mode is not None:
            request.view_modes.extend(view_modes_value(view_mode))
        return Viewer(self, self._call("OpenViewer", request))

    def slice(self, origin=(0, 0, 0), u=(2, 0, 0), v=(0, 2, 0), width: int = 256,
              height: int = 256, transfer: Optional[str] = None, contour_spacing: float = 0.25,
              range: float = 2.0) -> "Slice":  # noqa: A002 — the thesis's word
        """The scene's distance on the plane origin ± u ± v (§5.10), sampled width×height
        by the CPU evaluator, as a :class:`dfm.Slice` (``.distances`` H×W numpy array).
        ``transfer``: None (distances only), "isocontours", "inside_outside" (red outside,
        blue inside, fading over ``range``) or "stepped" (bands of ``contour_spacing``) adds
        an image (``.image``, ``.save_png(path)``); ``.save_matrix(path)`` writes the raw
        distances for gnuplot."""
        request = slice_request(origin, u, v, width, height, transfer, contour_spacing, range)
        return Slice(self._call("Slice", request), origin, u, v, transfer)

    # -- meshes in and out (§5.11) --
    def import_mesh(self, path, resolution: int = 128, margin: float = 0.1,
                    name: Optional[str] = None, parent=None, progress=None,
                    timeout: Optional[float] = None, fit: Optional[float] = None,
                    scale: Optional[float] = None) -> "ImportResult":
        """Uploads a mesh file (OFF, PLY, OBJ, STL; or a .df grid) and turns it into a
        distance_grid node: signed distances sampled on a grid with ``resolution`` samples
        along the box's longest side, over the mesh's bounding box plus ``margin`` (a
        fraction of the longest side) each side. The sign comes from the generalized
        winding number, so meshes with holes work. Returns a :class:`dfm.ImportResult`
        (``.node``, ``.grid_size``, ``.grid_bytes``). ``progress(fraction, stage)`` sees
        the job's progress; returning False cancels it (:class:`dfm.Cancelled`).

        Placement (one of the two): ``fit=SIZE`` scales the object so the largest side of
        its bounding box is SIZE world units and stands it on the ground (lowest point at
        y = 0) centred on the y axis; ``scale=S`` multiplies every coordinate by S about
        the file's origin. Neither: the file's units and position."""
        return import_mesh(self._transport, self.scene, str(path), resolution, margin, name,
                           parent, progress, timeout, fit, scale)

    def export_mesh(self, path, bounds, format: Optional[str] = None, mode: str = "delaunay",
                    facet_angle: float = 30.0, facet_size: float = 0.0,
                    facet_distance: float = 0.0, preview_resolution: int = 128,
                    samples_per_unit: int = 32, node=None, progress=None,
                    timeout: Optional[float] = None) -> "MeshReport":
        """Meshes the scene (or ``node``'s subtree, in place) inside ``bounds`` =
        (box_min, box_max) and writes ``path``; the format follows its extension ("off",
        "ply", "obj", "stl", "ply_ascii", "stl_ascii", or "df" for the sampled field) unless
        ``format`` says. ``mode`` "delaunay": CGAL's Mesh_3 with the facet criteria (angle
        in degrees, size and distance in world units; 0 = from the box); "preview": dual
        contouring on a ``preview_resolution`` grid, fast and with sharp edges. Returns the
        :class:`dfm.MeshReport` (counts, closed, manifold, self-intersecting, the field's
        largest |distance| at vertices and face centres). ``progress`` as for import_mesh."""
        return export_mesh(self._transport, str(path), bounds, format, mode, facet_angle,
                           facet_size, facet_distance, preview_resolution, samples_per_unit,
                           node, progress, timeout)

    # -- the shader panel (§5.2.4) --
    def image_texture(self, asset_id: int, max_size: int = 0) -> np.ndarray:
        """An image asset as the renderer samples it (the square texture layer, top row
        first), reduced to at most ``max_size`` pixels a side (0: all 1024): H×W×4 uint8."""
        import io
        from PIL import Image  # only for this call
        msg = self._call("GetImage", pb.GetImageRequest(asset_id=int(asset_id),
                                                         max_size=int(max_size)))
        return np.asarray(Image.open(io.BytesIO(msg.png)).convert("RGBA"))

    def shader(self) -> "ShaderInfo":
        """The generated fragment shader and the custom-shader state, as a
        :class:`dfm.ShaderInfo`."""
        return ShaderInfo.from_proto(self._call("GetShader", pb.GetShaderRequest()))

    def set_custom_shader(self, source: str, topology_revision: int = 0) -> "CustomShaderResult":
        """Compiles ``source`` (a whole fragment shader; start from
        ``client.shader().generated_source``) and serves it to every viewer instead of the
        generated one. Needs a server started with ``--allow-custom-shaders``
        (:class:`dfm.PermissionDenied` otherwise). A shader that does not compile raises
        :class:`dfm.ShaderCompileError` with ``.diagnostics`` by line, and the previous
        shader keeps serving. The next topology edit replaces a custom shader with the
        generated one (a SHADER_CHANGED event says so). ``topology_revision``: that of the
        :class:`dfm.ShaderInfo` the source came from; if the scene's shader changed since,
        :class:`dfm.FailedPrecondition` is raised instead of compiling a stale shader."""
        reply = self._call("SetCustomShader", pb.SetCustomShaderRequest(
            source=source, topology_revision=topology_revision))
        diagnostics = diagnostics_from_proto(reply)
        if not reply.ok:
            raise ShaderCompileError(diagnostics, reply.log)
        return CustomShaderResult(diagnostics, ShaderInfo.from_proto(reply.shader))

    def regenerate_shader(self) -> "ShaderInfo":
        """Serves the generated shader again (nothing happens when none is custom)."""
        return ShaderInfo.from_proto(self._call("RegenerateShader", pb.RegenerateShaderRequest()))

    def events(self, timeout: Optional[float] = None) -> Stream[SceneEvent]:
        """The scene's events (SubscribeScene) as :class:`dfm.SceneEvent`: a SNAPSHOT,
        then one event per accepted edit. Iteration ends when none arrives within
        ``timeout`` seconds (None: never); ``.cancel()`` ends the stream."""
        call = self._transport.stream("SubscribeScene", pb.SubscribeSceneRequest())
        scene = self.scene
        return Stream(call, lambda m: SceneEvent(scene, m), timeout, name="dfm-events")


def connect(address: str = DEFAULT_ADDRESS, token: Optional[str] = None,
            timeout: Optional[float] = 10.0, ca_cert=None) -> Client:
    """Connects to dfm-server at ``address`` ("host:port").

    ``token`` is sent as ``dfm-token`` metadata on every call (required by a server
    listening off loopback). ``ca_cert`` is the path of a PEM certificate that the
    server's TLS certificate is checked against (its ``--tls-cert`` file, or the CA that
    signed it); with it the connection speaks TLS, without it plaintext (a mismatch with
    the server is reported at once, saying which way). Waits up to ``timeout`` seconds for the server
    (:class:`dfm.Unavailable` otherwise), which is also the deadline of each call. Usable
    as a context manager: ``with dfm.connect(address) as client: ...``.
    """
    return Client(address, token, timeout, ca_cert)


# -- QueryDistance wire format ------------------------------------------------------

def _varint_bytes(v: int) -> bytes:
    out = bytearray()
    while True:
        b = v & 0x7F
        v >>= 7
        if v:
            out.append(b | 0x80)
        else:
            out.append(b)
            return bytes(out)


def _points_array(points) -> np.ndarray:
    """``points`` as a C-contiguous (N, 3) little-endian float32 array (one conversion,
    no per-point Python work), or ValueError."""
    try:
        pts = np.asarray(points)
        if pts.dtype.kind not in "biuf":
            raise TypeError(f"numbers expected, got dtype {pts.dtype}")
        with np.errstate(over="ignore"):  # too large for float32: inf, refused by the server
            pts = np.ascontiguousarray(pts, dtype="<f4")
    except (TypeError, ValueError) as e:
        raise ValueError(f"points must be an (N, 3) array of numbers: {e}") from None
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must have shape (N, 3), got {pts.shape}")
    return pts


def _pack_points(points: np.ndarray, want_ids: bool = False) -> bytes:
    """DistanceRequest, packed form: field 2 (points_f32) the float32 bytes, field 3
    (want_node_ids) when ids are wanted. ``points`` (N, 3) little-endian float32."""
    tail = b"\x18\x01" if want_ids else b""
    if points.size == 0:
        return tail
    data = memoryview(np.ascontiguousarray(points, dtype="<f4")).cast("B")
    return b"".join((b"\x12", _varint_bytes(data.nbytes), data, tail))


def _pack_points_repeated(points: np.ndarray) -> bytes:
    """DistanceRequest, repeated form (servers older than points_f32): field 1, packed
    floats; the reply always carries node ids."""
    data = np.ascontiguousarray(points, dtype="<f4").tobytes()
    if not data:
        return b""
    return b"\x0a" + _varint_bytes(len(data)) + data


def _read_varint(buf: bytes, pos: int) -> Tuple[int, int]:
    result = shift = 0
    while True:
        if pos >= len(buf):
            raise ValueError("truncated varint in DistanceResponse")
        b = buf[pos]
        pos += 1
        result |= (b & 0x7F) << shift
        if not b & 0x80:
            return result, pos
        shift += 7


def _decode_varints(chunk: bytes) -> np.ndarray:
    b = np.frombuffer(chunk, np.uint8)
    if b.size == 0:
        return np.zeros(0, np.uint32)
    last = (b & 0x80) == 0
    if not last[-1]:
        raise ValueError("truncated packed varints in DistanceResponse")
    ends = np.flatnonzero(last)
    starts = np.concatenate(([0], ends[:-1] + 1))
    value_index = np.cumsum(last) - last
    shift = (np.arange(b.size) - starts[value_index]) * 7
    contrib = (b & 0x7F).astype(np.uint64) << shift.astype(np.uint64)
    return np.add.reduceat(contrib, starts).astype(np.uint32)


def _unpack_distances(raw: bytes) -> Tuple[np.ndarray, np.ndarray]:
    """(distances, node_ids) of a serialized DistanceResponse, either form (the packed
    fields 4 and 5, or the repeated fields 1 and 2). The packed bytes are read in place."""
    view = memoryview(raw)
    dist, ids = [], []
    pos, n = 0, len(raw)
    while pos < n:
        key, pos = _read_varint(raw, pos)
        field, wire = key >> 3, key & 7
        if wire == 2:
            length, pos = _read_varint(raw, pos)
            if pos + length > n:
                raise ValueError("truncated field in DistanceResponse")
            chunk = view[pos:pos + length]
            pos += length
            if field in (1, 4):
                if length % 4:
                    raise ValueError(f"DistanceResponse field {field} holds {length} bytes, "
                                     "not whole float32 numbers")
                dist.append(np.frombuffer(chunk, "<f4"))
            elif field == 5:
                if length % 4:
                    raise ValueError(f"DistanceResponse node_ids_u32 holds {length} bytes, "
                                     "not whole uint32 numbers")
                ids.append(np.frombuffer(chunk, "<u4"))
            elif field == 2:
                ids.append(_decode_varints(chunk))
        elif wire == 0:
            value, pos = _read_varint(raw, pos)
            if field == 2:
                ids.append(np.array([value], np.uint32))
        elif wire == 5:
            if field == 1:
                dist.append(np.frombuffer(view[pos:pos + 4], "<f4"))
            pos += 4
        elif wire == 1:
            pos += 8
        else:
            raise ValueError(f"unexpected wire type {wire} in DistanceResponse")
    d = (dist[0] if len(dist) == 1 else np.concatenate(dist)) if dist else np.zeros(0, "<f4")
    i = (ids[0] if len(ids) == 1 else np.concatenate(ids)) if ids else np.zeros(0, "<u4")
    return d, i


def _size(v, what: str) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
        raise TypeError(f"{what} must be an integer, got {v!r}")
    if v < 0:
        raise ValueError(f"{what} must be positive, got {v}")
    return int(v)

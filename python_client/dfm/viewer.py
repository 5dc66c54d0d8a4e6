"""Viewers (thesis §5.3): cameras, size, layout, mode and selection, and their frames."""

import io
import os
import weakref
from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from dfm._stream import Stream
from dfm._stubs import pb
from dfm._transport import Transport
from dfm.analysis import slice_request
from dfm.camera import Camera, camera_proto
from dfm.errors import NotFound
from dfm.scene import Node, Scene, node_id

_ENCODINGS = {"jpeg": pb.ENCODING_JPEG, "jpg": pb.ENCODING_JPEG, "png": pb.ENCODING_PNG,
              "raw": pb.ENCODING_RAW_RGB, "raw_rgb": pb.ENCODING_RAW_RGB}
_ENCODING_NAMES = {pb.ENCODING_JPEG: "JPEG", pb.ENCODING_PNG: "PNG",
                   pb.ENCODING_RAW_RGB: "RAW_RGB"}
_LAYOUTS = {"single": pb.LAYOUT_SINGLE, "dual": pb.LAYOUT_DUAL, "quad": pb.LAYOUT_QUAD}
_VIEW_MODES = {"shaded": pb.VIEW_SHADED, "work_image": pb.VIEW_WORK_IMAGE,
               "shadows_ao": pb.VIEW_SHADOWS_AO}
_MODES = {"camera": pb.MODE_CAMERA, "select": pb.MODE_SELECT,
          "translate": pb.MODE_TRANSLATE, "rotate": pb.MODE_ROTATE, "scale": pb.MODE_SCALE}


def _enum(value, table: Dict[str, int], what: str, prefix: str) -> int:
    if isinstance(value, str):
        key = value.lower()
        if key.startswith(prefix):
            key = key[len(prefix):]
        if key in table:
            return table[key]
        raise ValueError(f"unknown {what} {value!r} (one of: {', '.join(table)})")
    if isinstance(value, int) and not isinstance(value, bool) and value in table.values():
        return value
    raise ValueError(f"unknown {what} {value!r} (one of: {', '.join(table)})")


def encoding_value(value) -> int:
    """The proto Encoding of "jpeg", "png" or "raw" (or the enum itself)."""
    return _enum(value, _ENCODINGS, "encoding", "encoding_")


def _name_of(value: int, table: Dict[str, int]) -> str:
    for k, v in table.items():
        if v == value:
            return k
    return str(value)


_QUALITY_FIELDS = ("encoding", "jpeg_quality", "subsample_while_interacting",
                   "interactive_scale", "interactive_jpeg_quality", "refine_delay_ms",
                   "supersample")


def quality_proto(quality: Optional[dict]) -> Optional["pb.ViewerQuality"]:
    """A ``dfm.v1.ViewerQuality`` from a dict with the proto's field names (encoding as
    "jpeg", "png" or "raw")."""
    if quality is None:
        return None
    if isinstance(quality, pb.ViewerQuality):
        return quality
    unknown = set(quality) - set(_QUALITY_FIELDS)
    if unknown:
        raise ValueError(f"unknown viewer quality field(s) {sorted(unknown)} (known: "
                         f"{', '.join(_QUALITY_FIELDS)})")
    q = dict(quality)
    if "encoding" in q:
        q["encoding"] = encoding_value(q["encoding"])
    return pb.ViewerQuality(**q)


def view_modes_value(view_mode) -> List[int]:
    """The proto ViewMode list of ``view_mode``: "shaded", "work_image" or "shadows_ao"
    (one for every layout cell), or a list of them, one per cell in camera order (the last
    entry also covers the cells after it)."""
    modes = [view_mode] if isinstance(view_mode, (str, int)) else list(view_mode)
    return [_enum(m, _VIEW_MODES, "view mode", "view_") for m in modes]


class Frame:
    """One rendered image: of a viewer's stream (``viewer.frames()``) or of
    ``client.render_frame``.

    Fields: ``sequence``, ``scene_revision``, ``state_revision``, ``width``, ``height``
    (of this image, reduced while interacting), ``full_width``, ``full_height``,
    ``encoding`` ("JPEG", "PNG" or "RAW_RGB"), ``data`` (the encoded bytes), ``reduced``,
    ``render_ms``, ``encode_ms``, ``program_error``; ``custom_shader`` (drawn by a
    client's custom shader), ``abandoned`` and ``abandoned_at_row`` (cut short by the
    server's frame budget: rows from there down are black) and ``notice`` (a sentence for
    the viewer, e.g. why it was abandoned). ``image`` decodes to an H×W×3 uint8
    array; in Jupyter a frame displays itself (``_repr_png_``).
    """

    def __init__(self, msg: "pb.Frame"):
        self.sequence: int = msg.sequence
        self.scene_revision: int = msg.scene_revision
        self.state_revision: int = msg.state_revision
        self.width: int = msg.width
        self.height: int = msg.height
        self.full_width: int = msg.full_width
        self.full_height: int = msg.full_height
        self.encoding: str = _ENCODING_NAMES.get(msg.encoding, str(msg.encoding))
        self.data: bytes = msg.data
        self.reduced: bool = msg.reduced
        self.render_ms: float = msg.render_ms
        self.encode_ms: float = msg.encode_ms
        self.program_error: str = msg.program_error
        self.custom_shader: bool = msg.custom_shader
        self.abandoned: bool = msg.abandoned
        self.abandoned_at_row: int = msg.abandoned_at_row
        self.notice: str = msg.notice
        self._image: Optional[np.ndarray] = None

    @property
    def image(self) -> np.ndarray:
        """The pixels: an H×W×3 uint8 array, rows top to bottom (decoded once)."""
        if self._image is None:
            self._image = self._decode()
        return self._image

    def _decode(self) -> np.ndarray:
        if self.encoding == "RAW_RGB":
            expected = self.width * self.height * 3
            if len(self.data) != expected:
                raise ValueError(f"RAW_RGB frame of {self.width}x{self.height} carries "
                                 f"{len(self.data)} bytes, expected {expected}")
            return np.frombuffer(self.data, np.uint8).reshape(self.height, self.width, 3).copy()
        from PIL import Image
        with Image.open(io.BytesIO(self.data)) as im:
            return np.asarray(im.convert("RGB"), dtype=np.uint8).copy()

    def to_pil(self):
        """The image as a ``PIL.Image.Image``."""
        from PIL import Image
        return Image.fromarray(self.image, "RGB")

    def png_bytes(self) -> bytes:
        """The image as PNG bytes (the data itself when the frame is PNG)."""
        if self.encoding == "PNG":
            return bytes(self.data)
        buf = io.BytesIO()
        self.to_pil().save(buf, format="PNG")
        return buf.getvalue()

    def _repr_png_(self) -> bytes:
        return self.png_bytes()

    def save(self, path: str) -> None:
        """Writes the image; the format follows the file's extension (.png, .jpg...).
        PNG and JPEG frames saved under their own extension are written as received."""
        ext = os.path.splitext(path)[1].lower()
        if (self.encoding == "PNG" and ext == ".png") or (
                self.encoding == "JPEG" and ext in (".jpg", ".jpeg")):
            with open(path, "wb") as f:
                f.write(self.data)
            return
        self.to_pil().save(path)

    def __repr__(self) -> str:
        reduced = " reduced" if self.reduced else ""
        return (f"<dfm.Frame #{self.sequence} rev {self.scene_revision} {self.width}x"
                f"{self.height} {self.encoding}{reduced} {self.render_ms:.1f} ms>")


@dataclass
class PickResult:
    """The result of a pick: ``node`` (None for the background), ``position`` (world
    position of the hit), ``depth`` (window depth in [0, 1], 1 = background),
    ``camera_index`` (the layout cell), ``scene_revision``."""

    node: Optional[Node]
    position: Tuple[float, float, float]
    depth: float
    camera_index: int
    scene_revision: int


def pick(transport: Transport, scene: Scene, request: "pb.PickRequest") -> PickResult:
    """Pick (through a viewer or a camera of its own) as a :class:`PickResult`."""
    r = transport.call("Pick", request)
    node = scene._handle(r.node_id) if r.node_id else None
    return PickResult(node, (r.position.x, r.position.y, r.position.z), r.depth,
                      r.camera_index, r.scene_revision)


class ViewerState:
    """A viewer's state (GetViewer/UpdateViewer): ``viewer_id``, ``width``, ``height``,
    ``layout`` ("single", "dual", "quad"), ``cameras`` (:class:`dfm.Camera` list),
    ``mode`` ("camera", "select", "translate", "rotate", "scale"), ``selected`` (a
    :class:`dfm.Node` or None), ``quality`` (dict), ``view_modes`` (one name per layout
    cell, the last covering the rest; empty: all "shaded"), ``state_revision``,
    ``client_name``."""

    def __init__(self, scene: Scene, msg: "pb.ViewerState"):
        self.viewer_id: int = msg.viewer_id
        self.width: int = msg.width
        self.height: int = msg.height
        self.layout: str = _name_of(msg.layout, _LAYOUTS)
        self.cameras: List[Camera] = [Camera.from_proto(c) for c in msg.cameras]
        self.mode: str = _name_of(msg.mode, _MODES)
        self.selected: Optional[Node] = scene._handle(msg.selected) if msg.selected else None
        q = msg.quality
        self.quality: dict = {
            "encoding": _ENCODING_NAMES.get(q.encoding, str(q.encoding)),
            "jpeg_quality": q.jpeg_quality,
            "subsample_while_interacting": q.subsample_while_interacting,
            "interactive_scale": q.interactive_scale,
            "interactive_jpeg_quality": q.interactive_jpeg_quality,
            "refine_delay_ms": q.refine_delay_ms,
            "supersample": q.supersample,
        }
        self.view_modes: List[str] = [_name_of(m, _VIEW_MODES) for m in msg.view_modes]
        self.state_revision: int = msg.state_revision
        self.client_name: str = msg.client_name
        self.message = msg

    @property
    def size(self):
        """(width, height)."""
        return (self.width, self.height)

    def __repr__(self) -> str:
        return (f"<dfm.ViewerState id={self.viewer_id} {self.width}x{self.height} "
                f"{self.layout} mode={self.mode} selected={self.selected} "
                f"rev={self.state_revision}>")


_UNSET = object()


class Viewer:
    """A viewer on the server (``client.open_viewer``): its own cameras, size, layout,
    mode and selection, and a stream of rendered frames. Close it with :meth:`close` or a
    ``with`` block. ``client`` is the :class:`dfm.Client` it belongs to (its transport and
    scene are what the viewer uses), ``state`` the OpenViewer reply."""

    def __init__(self, client, state: "pb.ViewerState"):
        self._transport: Transport = client._transport
        self._scene: Scene = client.scene
        self.id: int = state.viewer_id
        # Weak: a stream dropped by its reader is garbage-collected and cancels its call.
        self._streams: "weakref.WeakSet[Stream]" = weakref.WeakSet()
        self.closed = False

    def state(self) -> ViewerState:
        """The viewer's current state (GetViewer)."""
        msg = self._transport.call("GetViewer", pb.GetViewerRequest(viewer_id=self.id))
        return ViewerState(self._scene, msg)

    def update(self, camera: Optional[Camera] = None,
               cameras: Optional[Sequence[Camera]] = None,
               size: Optional[Sequence[int]] = None, layout: Optional[str] = None,
               mode: Optional[str] = None, selected=_UNSET, interacting: bool = False,
               quality: Optional[dict] = None, overlays=None,
               view_mode=None) -> ViewerState:
        """Changes some of the viewer's state; what is not given stays (all or nothing).

        ``camera`` replaces the first camera (keeping the others), ``cameras`` all of
        them; ``size`` is (width, height); ``layout`` "single", "dual" or "quad"; ``mode``
        "camera", "select", "translate", "rotate" or "scale"; ``selected`` a Node, an id
        or None (nothing); ``interacting=True`` marks the change as part of a drag
        (reduced frames follow); ``quality`` a dict of ViewerQuality fields; ``overlays``
        True, False or a dict such as ``{"grid": False}`` (see :meth:`Client.open_viewer`);
        ``view_mode`` "shaded", "work_image" (sphere-tracing steps per pixel, Fig. 4.14) or
        "shadows_ao" (shadow and AO terms only, Fig. 5.6e), or a list with one per layout
        cell. Switching modes never recompiles. Returns the new :class:`ViewerState`.
        """
        request = pb.UpdateViewerRequest(viewer_id=self.id, interacting=bool(interacting))
        if camera is not None and cameras is not None:
            raise ValueError("give camera (the first one) or cameras (all), not both")
        if camera is not None:
            current = self.state().message.cameras
            cameras = [camera_proto(camera)] + list(current[1:])
        if cameras is not None:
            request.set_cameras = True
            request.cameras.extend(camera_proto(c) for c in cameras)
        if size is not None:
            width, height = (int(v) for v in size)
            if width < 0 or height < 0:
                raise ValueError(f"size must be positive, got {tuple(size)}")
            request.set_size = True
            request.width, request.height = width, height
        if overlays is not None:
            request.set_overlays = True
            request.overlays.CopyFrom(overlays_proto(overlays))
        if layout is not None:
            request.set_layout = True
            request.layout = _enum(layout, _LAYOUTS, "layout", "layout_")
        if mode is not None:
            request.set_mode = True
            request.mode = _enum(mode, _MODES, "mode", "mode_")
        if selected is not _UNSET:
            request.set_selected = True
            request.selected = 0 if selected is None else node_id(selected, "selected")
        if quality is not None:
            request.set_quality = True
            request.quality.CopyFrom(quality_proto(quality))
        if view_mode is not None:
            request.set_view_modes = True
            request.view_modes.extend(view_modes_value(view_mode))
        return ViewerState(self._scene, self._transport.call("UpdateViewer", request))

    def frames(self, timeout: Optional[float] = None) -> Stream[Frame]:
        """The viewer's frames as they are rendered (SubscribeFrames): the current frame
        first, then one whenever the scene or the viewer's state changes.

        Iteration ends when no frame arrives within ``timeout`` seconds (None: never);
        ``stream.get(timeout)`` raises TimeoutError instead. ``stream.cancel()`` (or
        ``close()``, a ``with`` block) ends the stream; the viewer stays open until
        :meth:`close`.
        """
        # Frames are acknowledged as they are handed out, so the server renders for this
        # viewer only as fast as the script consumes them (max_unacked in dfm.proto).
        call = self._transport.stream(
            "SubscribeFrames", pb.SubscribeFramesRequest(viewer_id=self.id, keep_viewer=True,
                                                         max_unacked=2))
        transport, viewer_id = self._transport, self.id

        def acknowledge(frame) -> None:
            transport.call_async("AckFrames", pb.AckFramesRequest(viewer_id=viewer_id,
                                                                sequence=frame.sequence))

        stream = Stream(call, Frame, timeout, name=f"dfm-frames-{self.id}", on_take=acknowledge)
        self._streams.add(stream)
        return stream

    def pick(self, x: int, y: int, select: bool = False) -> Optional[Node]:
        """The object under pixel (x, y) of the viewer (its cameras, layout and size;
        (0, 0) is the top-left corner) or None; ``select=True`` also makes it the
        viewer's selection."""
        return self.pick_hit(x, y, select).node

    def pick_hit(self, x: int, y: int, select: bool = False) -> PickResult:
        """Like :meth:`pick`, with the hit position, depth and layout cell."""
        return pick(self._transport, self._scene,
                    pb.PickRequest(viewer_id=self.id, x=_pixel(x, "x"), y=_pixel(y, "y"),
                                   select=bool(select)))

    # -- manipulators (§5.7): the server does the math, as for dfm-gui --
    def manipulate(self, phase: str, x: float, y: float, handle: Optional[str] = None) -> dict:
        """One manipulator command (Manipulate in dfm.proto) at pixel (x, y) of the
        viewer's full-size frame. ``phase``: "hover", "begin", "drag", "end" or "cancel";
        ``handle`` (begin only) e.g. "translate_x", "rotate_y", "scale_uniform"; None
        grabs the handle under the cursor. Acts on the selection in the viewer's mode.

        Returns a dict: ``handle`` (name, or None when there is none under the cursor),
        ``node`` (the transform or scale node being edited), ``translation``, ``rotation``
        (x, y, z, w), ``scale``, ``angle_degrees``, ``factor``, ``center``, ``revision``.
        """
        phases = {"hover": pb.ManipulateRequest.HOVER, "begin": pb.ManipulateRequest.BEGIN,
                  "drag": pb.ManipulateRequest.DRAG, "end": pb.ManipulateRequest.END,
                  "cancel": pb.ManipulateRequest.CANCEL}
        if phase not in phases:
            raise ValueError(f"unknown phase {phase!r}; known: {', '.join(phases)}")
        handle_value = pb.HANDLE_NONE
        if handle is not None:
            try:
                handle_value = pb.ManipulatorHandle.Value("HANDLE_" + str(handle).upper())
            except ValueError:
                raise ValueError(f"unknown handle {handle!r}") from None
        r = self._transport.call("Manipulate", pb.ManipulateRequest(
            viewer_id=self.id, phase=phases[phase], x=float(x), y=float(y), handle=handle_value))
        v3 = lambda v: (v.x, v.y, v.z)  # noqa: E731
        name = pb.ManipulatorHandle.Name(r.handle)[len("HANDLE_"):].lower()
        return {"handle": None if r.handle == pb.HANDLE_NONE else name,
                "node": self._scene.node(r.node_id) if r.node_id else None,
                "translation": v3(r.translation), "rotation": tuple(r.rotation),
                "scale": v3(r.scale), "angle_degrees": r.angle_degrees, "factor": r.factor,
                "center": v3(r.center), "revision": r.revision}

    def drag(self, start: Sequence[float], end: Sequence[float], steps: int = 10,
             handle: Optional[str] = None) -> Optional[dict]:
        """A whole manipulator drag from pixel ``start`` to ``end`` in ``steps`` moves:
        begin, drags, end (one undo step), acting on the viewer's selection in its mode.
        ``handle`` (e.g. "translate_x") grabs that handle wherever ``start`` is, so a drag
        may begin on a point of the object (found with :meth:`pick`); None grabs the handle
        drawn under ``start``. Returns the last :meth:`manipulate` dict (``node``, the
        transform or scale node edited; ``translation``, ``rotation``, ``scale``, ...), or
        None when nothing was grabbed (no handle under ``start`` and none named, or
        nothing selected) and nothing changed."""
        begun = self.manipulate("begin", start[0], start[1], handle)
        if begun["handle"] is None:
            return None
        result = begun
        for i in range(1, max(int(steps), 1) + 1):
            t = i / max(int(steps), 1)
            result = self.manipulate("drag", start[0] + (end[0] - start[0]) * t,
                                     start[1] + (end[1] - start[1]) * t)
        self.manipulate("end", end[0], end[1])
        return result

    def frame_selection(self, camera_index: int = 0) -> ViewerState:
        """Points camera ``camera_index`` at the selected object so it shows whole (F in
        dfm-gui). FailedPrecondition when nothing is selected."""
        return ViewerState(self._scene, self._transport.call(
            "FrameSelection", pb.FrameSelectionRequest(viewer_id=self.id,
                                                       camera_index=int(camera_index))))

    def close(self) -> None:
        """Closes the viewer on the server and ends its frame streams. Idempotent."""
        if self.closed:
            return
        self.closed = True
        for s in list(self._streams):
            s.cancel()
        self._streams.clear()
        try:
            self._transport.call("CloseViewer", pb.CloseViewerRequest(viewer_id=self.id))
        except NotFound:
            pass  # already gone (timed out or closed elsewhere)

    def __enter__(self) -> "Viewer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"<dfm.Viewer id={self.id}{' closed' if self.closed else ''}>"


def _pixel(v, what: str) -> int:
    v = int(v)
    if v < 0:
        raise ValueError(f"pixel {what} must be >= 0, got {v}")
    return v


def overlays_proto(overlays) -> "pb.ViewerOverlays":
    """ViewerOverlays from True (all shown), False (none) or a dict with any of the keys
    "grid", "axes", "manipulators" (True: shown; missing keys are shown) and
    "slice_plane": a dict of :meth:`Client.slice`'s plane arguments (``origin``, ``u``,
    ``v``, ``transfer``, ``contour_spacing``, ``range``) to draw the distance-analysis
    plane in the 3D view (missing: none)."""
    plane = None
    if overlays is True or overlays is False:
        shown = {"grid": overlays, "axes": overlays, "manipulators": overlays}
    elif isinstance(overlays, dict):
        unknown = set(overlays) - {"grid", "axes", "manipulators", "slice_plane"}
        if unknown:
            raise ValueError(f"unknown overlays {sorted(unknown)}; "
                             "known: grid, axes, manipulators, slice_plane")
        shown = {k: bool(overlays.get(k, True)) for k in ("grid", "axes", "manipulators")}
        plane = overlays.get("slice_plane")
    else:
        raise TypeError(f"overlays must be True, False or a dict, got {overlays!r}")
    msg = pb.ViewerOverlays(hide_grid=not shown["grid"], hide_axes=not shown["axes"],
                            hide_manipulators=not shown["manipulators"])
    if plane is not None:
        p = dict(origin=(0, 0, 0), u=(2, 0, 0), v=(0, 2, 0), transfer="inside_outside",
                 contour_spacing=0.25, range=2.0)
        bad = set(plane) - set(p)
        if bad:
            raise ValueError(f"unknown slice_plane keys {sorted(bad)}; known: {sorted(p)}")
        p.update(plane)
        msg.show_slice_plane = True
        msg.slice_plane.CopyFrom(slice_request(p["origin"], p["u"], p["v"], 0, 0, p["transfer"],
                                               p["contour_spacing"], p["range"]))
    return msg

"""The shared scene: :class:`Scene` (``client.scene``) and :class:`Node` handles.

A scene talks to the server through its :class:`dfm._transport.Transport`; a node handle
through the scene it came from.
"""

import inspect
import math
import numbers
from dataclasses import dataclass, field
from typing import (Callable, ContextManager, Dict, Iterable, List, Optional, Sequence, Tuple,
                    Union)

import numpy as np

from dfm._stubs import pb
from dfm._transport import Transport
from dfm._values import Value, params_dict, vec3
from dfm.catalogue import Catalogue, KindInfo, kind_name_of
from dfm.errors import NotFound, Unimplemented

ROOT_ID = 1
DISTANCE_FIELD_ID = 2
LIGHTING_ID = 3

NodeRef = Union["Node", int]

# Material ``type`` values (the catalogue's ints) by name.
MATERIAL_TYPES = {"color": 0, "image": 1, "checker": 2, "wood": 3, "marble": 4}
# Primitive ``mapping`` values (§4.5.1) by name.
MAPPINGS = {"auto": 0, "sphere": 1, "box": 2, "cylinder": 3, "torus": 4, "bounding_box": 5,
            "planar": 6}
# Lighting ``background_mode`` values by name.
BACKGROUND_MODES = {"color": 0, "sphere": 1, "box": 2}
# Parameters that name a node (a Node may be passed for them).
_NODE_PARAMS = ("material", "displacement", "environment")
_NAMED_VALUES = {"type": MATERIAL_TYPES, "mapping": MAPPINGS, "background_mode": BACKGROUND_MODES}


def _resolve_params(params: dict) -> dict:
    """Nodes for material references become their ids; names of material types, mappings
    and background modes become their numbers (unknown names raise ValueError)."""
    out = dict(params)
    for key in _NODE_PARAMS:
        if key in out and isinstance(out[key], Node):
            out[key] = out[key].id
    for key, table in _NAMED_VALUES.items():
        if key in out and isinstance(out[key], str):
            if out[key] not in table:
                raise ValueError(f"unknown {key} {out[key]!r}; known: {', '.join(table)}")
            out[key] = table[out[key]]
    return out


@dataclass(frozen=True)
class AssetInfo:
    """A scene asset: a distance grid or an image (``kind`` "grid" or "image")."""
    id: int
    kind: str
    name: str
    byte_size: int
    width: int
    height: int
    depth: int
    format: str


@dataclass(frozen=True)
class NodeSnapshot:
    """A node as the server sent it at one moment (``Node.snapshot``): ``id``, ``kind``,
    ``name``, ``parent`` (id, 0 for the root), ``children`` (ids, in order), ``params``
    (name → float or tuple)."""

    id: int
    kind: str
    name: str
    parent: int
    children: Tuple[int, ...]
    params: Dict[str, Value] = field(default_factory=dict)

    @classmethod
    def from_proto(cls, node: "pb.Node", catalogue=None) -> "NodeSnapshot":
        return cls(node.id, kind_name_of(node, catalogue), node.name, node.parent,
                   tuple(node.children), params_dict(node.params))


def node_id(ref: NodeRef, what: str = "node") -> int:
    """The id of a :class:`Node` or an int id (0 allowed only where documented)."""
    if isinstance(ref, Node):
        return ref.id
    if isinstance(ref, (numbers.Integral, np.integer)) and not isinstance(ref, bool):
        if ref < 0 or ref > 0xFFFFFFFF:
            raise ValueError(f"{what} id must be a 32-bit unsigned number, got {ref}")
        return int(ref)
    raise TypeError(f"{what} must be a dfm.Node or a node id, got {type(ref).__name__} "
                    f"{ref!r}")


def _quat_mul(a: Sequence[float], b: Sequence[float]) -> Tuple[float, float, float, float]:
    """Hamilton product a * b of quaternions (x, y, z, w): rotate by b, then by a."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz)


_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}

# Wrappers that only place an object (no change of shape): a chain of them, each with the
# object as its only child, belongs to the object (see Node.translate).
_PLACEMENT_KINDS = ("rigid_transform", "uniform_scale", "scale")


def _quat_matrix(q: Sequence[float]) -> np.ndarray:
    """The rotation matrix of the unit quaternion (x, y, z, w)."""
    x, y, z, w = (float(c) for c in q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _own_affine(snap: "NodeSnapshot") -> Tuple[np.ndarray, np.ndarray]:
    """(A, b) with child-space point p at A p + b in the node's parent space: the node's
    own placement (server/scene/manipulator.cpp own_matrix); identity for other kinds."""
    if snap.kind == "rigid_transform":
        return _quat_matrix(snap.params["rotation"]), np.array(snap.params["translation"], float)
    if snap.kind == "uniform_scale":
        return np.eye(3) * float(snap.params["factor"]), np.zeros(3)
    if snap.kind == "scale":
        return np.diag(np.array(snap.params["factors"], float)), np.zeros(3)
    return np.eye(3), np.zeros(3)


def _matrix_quat(m: np.ndarray) -> Tuple[float, float, float, float]:
    """The unit quaternion (x, y, z, w) of a rotation matrix."""
    t = m[0, 0] + m[1, 1] + m[2, 2]
    if t > 0:
        r = math.sqrt(1 + t) * 2
        q = ((m[2, 1] - m[1, 2]) / r, (m[0, 2] - m[2, 0]) / r, (m[1, 0] - m[0, 1]) / r, 0.25 * r)
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        r = math.sqrt(1 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        q = (0.25 * r, (m[0, 1] + m[1, 0]) / r, (m[0, 2] + m[2, 0]) / r, (m[2, 1] - m[1, 2]) / r)
    elif m[1, 1] > m[2, 2]:
        r = math.sqrt(1 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        q = ((m[0, 1] + m[1, 0]) / r, 0.25 * r, (m[1, 2] + m[2, 1]) / r, (m[0, 2] - m[2, 0]) / r)
    else:
        r = math.sqrt(1 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
        q = ((m[0, 2] + m[2, 0]) / r, (m[1, 2] + m[2, 1]) / r, 0.25 * r, (m[1, 0] - m[0, 1]) / r)
    n = math.sqrt(sum(c * c for c in q))
    return tuple(float(c / n) for c in q)


def axis_angle_axis(axis) -> Tuple[float, float, float]:
    """The 3-vector of an axis given as a vector or "x", "y", "z"."""
    if isinstance(axis, str):
        if axis.lower() not in _AXES:
            raise ValueError(f"axis must be 'x', 'y', 'z' or a 3-vector, got {axis!r}")
        return _AXES[axis.lower()]
    return vec3(axis, "rotation axis")


def axis_angle_quat(axis, degrees: float) -> Tuple[float, float, float, float]:
    """The unit quaternion (x, y, z, w) of a rotation by ``degrees`` about ``axis`` (a
    3-vector, or "x", "y", "z")."""
    if isinstance(axis, str):
        if axis.lower() not in _AXES:
            raise ValueError(f"axis must be 'x', 'y', 'z' or a 3-vector, got {axis!r}")
        axis = _AXES[axis.lower()]
    x, y, z = vec3(axis, "rotation axis")
    norm = math.sqrt(x * x + y * y + z * z)
    if norm == 0.0 or not math.isfinite(norm):
        raise ValueError(f"rotation axis must be a non-zero finite vector, got {axis!r}")
    half = 0.5 * math.radians(float(degrees))
    s = math.sin(half) / norm
    return (x * s, y * s, z * s, math.cos(half))


class Node:
    """A handle on one node of the server's scene, by id.

    ``id`` and ``kind`` never change; ``name``, ``parent``, ``children`` and ``params`` are
    fetched fresh from the server on every access (``snapshot`` keeps the last values
    seen). Two handles are equal when their ids are.

    >>> s = client.scene.sphere(radius=1.5)
    >>> s["radius"]
    1.5
    >>> s.set(radius=2).rename("Ball")
    >>> t = s.translate(0, 2, 0)      # the rigid_transform above the sphere
    """

    def __init__(self, scene: "Scene", id: int, kind: Optional[str] = None,
                 snapshot: Optional[NodeSnapshot] = None):
        self._scene = scene
        self._id = int(id)
        self._kind = kind if kind is not None else (snapshot.kind if snapshot else None)
        self.snapshot: Optional[NodeSnapshot] = snapshot

    # -- identity --
    @property
    def id(self) -> int:
        """The node's id (stable, never reused while the server runs)."""
        return self._id

    @property
    def kind(self) -> str:
        """The catalogue name of the node's kind ("sphere", "rigid_transform"...)."""
        if self._kind is None:
            self._kind = self.data().kind
        return self._kind

    @property
    def kind_info(self) -> KindInfo:
        """The catalogue entry of the node's kind."""
        return self._scene._catalogue.kind(self.kind)

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Node):
            return other._id == self._id
        return NotImplemented

    def __hash__(self) -> int:
        return hash(("dfm.Node", self._id))

    def __repr__(self) -> str:
        """``<dfm.Node 17 sphere 'Ball'>``: the id, the kind and the name. A handle that
        knows neither yet (a picked node, a selection) fetches them once (GetNode); when
        that fails (the node is gone, the client closed) the repr says what it knows."""
        if self.snapshot is None:
            try:
                self.data()
            except Exception:  # noqa: BLE001 — a repr never raises
                pass
        kind = f" {self._kind}" if self._kind else ""
        name = f" {self.snapshot.name!r}" if self.snapshot is not None else ""
        return f"<dfm.Node {self._id}{kind}{name}>"

    # -- fresh data --
    def data(self) -> NodeSnapshot:
        """Fetches the node (GetNode) and returns its :class:`NodeSnapshot`; NotFound
        when it no longer exists."""
        msg = self._scene._transport.call("GetNode", pb.GetNodeRequest(id=self._id))
        self.snapshot = NodeSnapshot.from_proto(msg, self._scene._catalogue)
        self._kind = self.snapshot.kind
        return self.snapshot

    refresh = data

    def exists(self) -> bool:
        """True while the node is in the scene."""
        try:
            self.data()
        except NotFound:
            return False
        return True

    @property
    def name(self) -> str:
        """The node's name ("Sphere 1")."""
        return self.data().name

    @property
    def parent(self) -> Optional["Node"]:
        """The parent node (with a fresh snapshot), or None for the root."""
        pid = self.data().parent
        return self._scene.node(pid) if pid else None

    @property
    def children(self) -> List["Node"]:
        """The children, in order (a difference subtracts the rest from the first), each
        with a fresh snapshot."""
        return [self._scene.node(c) for c in self.data().children]

    @property
    def params(self) -> Dict[str, Value]:
        """Every parameter of the node: name → float (scalars) or tuple of floats."""
        return dict(self.data().params)

    def __getitem__(self, param: str) -> Value:
        params = self.params
        if param not in params:
            raise KeyError(f"{self.kind} has no parameter {param!r} (its parameters: "
                           f"{', '.join(params) or 'none'})")
        return params[param]

    def __setitem__(self, param: str, value) -> None:
        self.set(**{param: value})

    # -- edits --
    def set(self, **params) -> "Node":
        """Sets some parameters (all or none are applied; ranges are checked by the
        server, which raises InvalidArgument with its reason). Returns the node."""
        if not params:
            return self
        request = pb.SetParamsRequest(id=self._id,
                                      params=self.kind_info.encode_params(_resolve_params(params)))
        self._scene._transport.call("SetParams", request)
        return self

    def rename(self, name: str) -> "Node":
        """Renames the node (1..128 bytes). Returns the node."""
        if not isinstance(name, str):
            raise TypeError(f"a node name is a string, got {type(name).__name__}")
        self._scene._transport.call("RenameNode", pb.RenameNodeRequest(id=self._id, name=name))
        return self

    def delete(self, subtree: bool = False) -> int:
        """Deletes the node; one with children only with ``subtree=True`` (then all of
        them). Returns the scene revision after the edit."""
        response = self._scene._transport.call("DeleteNode",
                                      pb.DeleteNodeRequest(id=self._id, subtree=bool(subtree)))
        return response.revision

    def move(self, parent: NodeRef, index: int = -1) -> "Node":
        """Re-parents and/or reorders the node: ``index`` is its position among the new
        parent's children after the move, -1 = last. Returns the node."""
        request = pb.MoveNodeRequest(id=self._id, new_parent=node_id(parent, "parent"),
                                     index=int(index))
        self._scene._transport.call("MoveNode", request)
        return self

    # -- manipulators --
    def _single_child_parent(self, kind: str) -> Optional[NodeSnapshot]:
        """The parent's snapshot when it is a ``kind`` node whose only child is this."""
        pid = self.data().parent
        if not pid:
            return None
        parent = self._scene._handle(pid).data()
        if parent.kind == kind and parent.children == (self._id,):
            return parent
        return None

    def _wrap_or_update(self, kind: str, param: str, initial, combine) -> "Node":
        parent = self._single_child_parent(kind)
        if parent is not None:
            handle = Node(self._scene, parent.id, parent.kind, parent)
            return handle.set(**{param: combine(parent.params[param])})
        return self._scene.add(kind, self, **{param: initial})

    def placement(self) -> List[NodeSnapshot]:
        """The wrappers that place this object, innermost first: the chain of
        ``rigid_transform``, ``uniform_scale`` and ``scale`` nodes above it, each with the
        node below as its only child (this node itself first when it is one of them).
        :meth:`translate`, :meth:`rotate` and operators act on this chain as a whole."""
        cur = self.data()
        chain = [cur] if cur.kind in _PLACEMENT_KINDS else []
        while cur.parent:
            parent = self._scene._handle(cur.parent).data()
            if parent.kind not in _PLACEMENT_KINDS or parent.children != (cur.id,):
                break
            chain.append(parent)
            cur = parent
        return chain

    def placed(self) -> "Node":
        """The outermost wrapper of :meth:`placement`, or the node itself: what an
        operator adopts when given this node, so the object keeps where it is."""
        chain = self.placement()
        if not chain:
            return self
        top = chain[-1]
        return Node(self._scene, top.id, top.kind, top)

    def _world_linear(self, node_id: int) -> np.ndarray:
        """The linear part of the map from the space of ``node_id``'s children to the
        world (placement kinds only; other transforms count as identity)."""
        m = np.eye(3)
        while node_id:
            snap = self._scene._handle(node_id).data()
            a, _ = _own_affine(snap)
            m = a @ m
            node_id = snap.parent
        return m

    def _placement_frame(self):
        """(top, chain, L, origin): the chain's outermost node, the chain, the linear map
        from the top's parent space to the world, and the object's origin (the point
        that is (0, 0, 0) for this node's shape) in the top's parent space."""
        chain = self.placement()
        top = chain[-1] if chain else self.data()
        lin = self._world_linear(top.parent)
        origin = np.zeros(3)
        for snap in chain:  # innermost first: apply each wrapper to the point
            a, b = _own_affine(snap)
            origin = a @ origin + b
        return top, chain, lin, origin

    def translate(self, x, y: Optional[float] = None, z: Optional[float] = None) -> "Node":
        """Moves the object by (x, y, z) world units (also accepts one 3-vector), wherever
        its wrappers put it.

        The move goes to the outermost wrapper of :meth:`placement` when that is a
        ``rigid_transform`` (its translation grows); otherwise the whole chain is wrapped
        in a new ``rigid_transform``, so a scale already there never scales the move.
        Offsets are converted into the space of the chain's parent, so an object inside
        a scaled group still moves by world units. Returns the transform. A light's own
        ``position`` moves instead (and the light is returned).
        """
        delta = vec3(x if y is None and z is None else (x, y, z), "translation")
        if self.kind_info.category == "light" and "position" in self.kind_info.params:
            old = self["position"]
            return self.set(position=tuple(o + d for o, d in zip(old, delta)))
        top, _, lin, _ = self._placement_frame()
        local = np.linalg.solve(lin, np.array(delta, float))
        if top.kind == "rigid_transform":
            handle = Node(self._scene, top.id, top.kind, top)
            old = np.array(top.params["translation"], float)
            return handle.set(translation=tuple(float(v) for v in old + local))
        return self._scene.add("rigid_transform", top.id,
                               translation=tuple(float(v) for v in local))

    def rotate(self, axis, degrees: float) -> "Node":
        """Turns the object by ``degrees`` about a world ``axis`` (a 3-vector or
        "x"/"y"/"z") through the object's own origin, wherever its wrappers put it.

        Same rule as :meth:`translate`: the outermost ``rigid_transform`` of the
        placement is composed (its rotation and translation, so the origin stays put),
        otherwise the chain is wrapped in a new ``rigid_transform``. Returns the
        transform.
        """
        axis_angle_quat(axis, degrees)  # checks the axis before anything is sent
        top, _, lin, origin = self._placement_frame()
        # The world axis in the chain's parent space (exact when that space is only
        # rotated and uniformly scaled, as placements are).
        axis_local = np.linalg.solve(lin, np.array(axis_angle_axis(axis), float))
        q = axis_angle_quat(tuple(float(v) for v in axis_local), degrees)
        r = _quat_matrix(q)
        if top.kind == "rigid_transform":
            handle = Node(self._scene, top.id, top.kind, top)
            t = np.array(top.params["translation"], float)
            return handle.set(rotation=_matrix_quat(r @ _quat_matrix(top.params["rotation"])),
                              translation=tuple(float(v) for v in r @ (t - origin) + origin))
        return self._scene.add("rigid_transform", top.id, rotation=q,
                               translation=tuple(float(v) for v in origin - r @ origin))

    def scale(self, s) -> "Node":
        """Scales the object in place, about its own origin and along its own axes: a
        number makes or multiplies a ``uniform_scale`` directly above it (``factor``), a
        3-vector a non-uniform ``scale`` (``factors``).

        An existing single-child parent of that kind is multiplied, otherwise the node is
        wrapped in a new one, inside any transform that places it, so the object does
        not move. Returns the scale node.
        """
        if isinstance(s, (numbers.Real, np.number)) and not isinstance(s, bool):
            factor = float(s)
            return self._wrap_or_update("uniform_scale", "factor", factor,
                                        lambda old: old * factor)
        factors = vec3(s, "scale factors")
        return self._wrap_or_update("scale", "factors", factors,
                                    lambda old: tuple(o * f for o, f in zip(old, factors)))


@dataclass
class SceneData:
    """The whole scene at one revision (``client.scene.get()``, SNAPSHOT events).

    ``nodes`` are :class:`Node` handles in pre-order from the root, each with its
    ``snapshot``; ``render_settings`` maps setting names to values."""

    revision: int
    topology_revision: int
    nodes: List[Node]
    render_settings: Dict[str, Value]
    undo_label: str
    redo_label: str

    def node(self, id: int) -> Node:
        """The node with this id (KeyError if absent)."""
        for n in self.nodes:
            if n.id == id:
                return n
        raise KeyError(f"no node with id {id} in the scene at revision {self.revision}")

    def snapshots(self) -> List[NodeSnapshot]:
        """Every node's snapshot, in pre-order."""
        return [n.snapshot for n in self.nodes]


class Scene:
    """The server's scene (``client.scene``): add nodes, find them, render settings.

    Besides :meth:`add`, there is one method per node kind of the server's catalogue:
    primitives (``sphere``, ``box``, ``cylinder``...) and lights take parameters only;
    transforms and operators (``rigid_transform``, ``union``, ``difference``,
    ``smooth_union``...) take the nodes they wrap first. ``help(client.scene.sphere)``
    lists a kind's parameters with defaults and ranges.
    """

    def __init__(self, transport: Transport, catalogue: Catalogue,
                 group: Callable[[str], ContextManager]):
        self._transport = transport
        self._catalogue = catalogue
        self._group = group  # client.group: an undo step around several edits

    def _handle(self, id: int, snapshot: Optional[NodeSnapshot] = None) -> Node:
        return Node(self, id, snapshot.kind if snapshot else None, snapshot)

    def _from_proto(self, msg: "pb.Node") -> Node:
        return self._handle(msg.id, NodeSnapshot.from_proto(msg, self._catalogue))

    # -- adding --
    def add(self, kind: str, *children: NodeRef, name: Optional[str] = None,
            parent: Optional[NodeRef] = None, index: int = -1, **params) -> Node:
        """Adds a node of ``kind`` (a catalogue name) and returns it.

        ``children`` (Nodes or ids) are existing nodes the new node adopts, in order:
        that is how transforms and operators are made; the new node takes the place of
        the first of them. ``parent`` (default: Distance Field, or Lighting for a light)
        and ``index`` (-1 = last) place it; ``name`` defaults to "<Display> <n>";
        ``params`` override the catalogue defaults.

        Unknown kinds or parameter names and wrongly shaped values raise ValueError or
        TypeError before anything is sent; out-of-range values raise
        :class:`dfm.InvalidArgument` with the server's reason.
        """
        info = self._catalogue.kind(kind)
        if not info.addable:
            raise ValueError(f"{kind!r} is a fixed node of every scene and cannot be added")
        if info.category == "operator":
            # An operator takes each object where it is: with the wrappers that exist
            # only to place it (Node.placed), not out of them.
            children = tuple(c.placed() if isinstance(c, Node) else
                             self._handle(node_id(c, "child")).placed() for c in children)
        request = pb.AddNodeRequest(kind_name=info.name, index=int(index),
                                    params=info.encode_params(_resolve_params(params)),
                                    adopt=[node_id(c, "child") for c in children])
        if parent is not None:
            request.parent = node_id(parent, "parent")
        if name is not None:
            if not isinstance(name, str):
                raise TypeError(f"a node name is a string, got {type(name).__name__}")
            request.name = name
        response = self._transport.call("AddNode", request)
        if response.HasField("node"):
            return self._from_proto(response.node)
        handle = self._handle(response.id)
        handle.data()
        return handle

    def light(self, name: Optional[str] = None, **params) -> Node:
        """Adds a point light under Lighting (``position``, ``color``, ``intensity``,
        ``shadow`` 0/1/2, ``penumbra``)."""
        return self.add("point_light", name=name, **params)

    def material(self, type: Union[str, int] = "color", name: Optional[str] = None,
                 **params) -> Node:
        """Adds a material under Lighting (§5.9): ``type`` "color", "checker", "wood" or
        "marble" (image materials come from :meth:`image`), with ``color``, ``color2``,
        ``frequency``, ``turbulence``. Assign it with ``node.set(material=m)``."""
        return self.add("material", name=name, type=type, **params)

    def image(self, source, name: Optional[str] = None, **params) -> Node:
        """Uploads a PNG or JPEG image (a path or the file's bytes) and returns the new
        image material naming it (one undoable step). Files that are not PNG or JPEG,
        are damaged, exceed 8 MiB or 4096 pixels on a side raise
        :class:`dfm.InvalidArgument` and store nothing. Use the material as a colour
        texture (``material=``), a displacement map (``displacement=``) or an environment
        (``client.scene.lighting.set(background_mode="sphere", environment=m)``)."""
        if isinstance(source, (bytes, bytearray, memoryview)):
            data = bytes(source)
            default_name = "Image"
        else:
            with open(source, "rb") as f:
                data = f.read()
            import os
            default_name = os.path.splitext(os.path.basename(str(source)))[0] or "Image"
        info = self._catalogue.kind("material")
        request = pb.AddImageRequest(name=name if name is not None else default_name, data=data,
                                     params=info.encode_params(_resolve_params(params)))
        response = self._transport.call("AddImage", request)
        return self._from_proto(response.node)

    def assets(self) -> List[AssetInfo]:
        """The scene's assets (grids and images), by id."""
        msg = self._transport.call("GetScene", pb.GetSceneRequest())
        return [AssetInfo(a.id, a.kind, a.name, a.byte_size, a.width, a.height, a.depth, a.format)
                for a in msg.assets]

    def materials(self) -> List[Node]:
        """The material nodes, in order."""
        return [n for n in self.lighting.children if n.kind == "material"]

    # -- finding --
    def get(self) -> SceneData:
        """The whole scene (GetScene) as :class:`SceneData`."""
        return self._scene_data(self._transport.call("GetScene", pb.GetSceneRequest()))

    def _scene_data(self, msg: "pb.Scene") -> SceneData:
        return SceneData(msg.revision, msg.topology_revision,
                         [self._from_proto(n) for n in msg.nodes],
                         params_dict(msg.render_settings), msg.undo_label, msg.redo_label)

    def nodes(self) -> List[Node]:
        """Every node, parents before children (pre-order from the root)."""
        return self.get().nodes

    def node(self, id: int) -> Node:
        """The node with this id; :class:`dfm.NotFound` if there is none."""
        handle = self._handle(node_id(id))
        handle.data()
        return handle

    def find(self, name: str) -> Optional[Node]:
        """The first node (pre-order) called ``name``, or None."""
        for n in self.nodes():
            if n.snapshot.name == name:
                return n
        return None

    def find_all(self, kind: Optional[str] = None, name: Optional[str] = None) -> List[Node]:
        """Every node of ``kind`` and/or called ``name``."""
        return [n for n in self.nodes()
                if (kind is None or n.kind == kind) and (name is None or n.snapshot.name == name)]

    @property
    def root(self) -> Node:
        """The root node (id 1)."""
        return Node(self, ROOT_ID, "root")

    @property
    def distance_field(self) -> Node:
        """"Distance Field" (id 2), the parent of every object."""
        return Node(self, DISTANCE_FIELD_ID, "distance_field")

    @property
    def lighting(self) -> Node:
        """"Lighting" (id 3), the parent of the lights; its params are the ambient
        colour, specular exponent and background colour."""
        return Node(self, LIGHTING_ID, "lighting")

    @property
    def revision(self) -> int:
        """The current scene revision."""
        return self.get().revision

    # -- render settings --
    def render_settings(self) -> Dict[str, Value]:
        """The ray-marching settings (max_steps, epsilon, ...): name → value."""
        return self.get().render_settings

    def set_render_settings(self, **settings) -> int:
        """Sets some ray-marching settings (names from the catalogue's render settings;
        all or none). Returns the scene revision after the edit."""
        request = pb.SetRenderSettingsRequest(
            settings=self._catalogue.encode_render_settings(settings))
        return self._transport.call("SetRenderSettings", request).revision

    def clear(self, lights: bool = False) -> int:
        """Deletes every object under Distance Field (and every light and material too
        with ``lights=True``, an environment image included), as one undo step in one
        server call (ClearScene). Returns the scene revision after it."""
        request = pb.ClearSceneRequest(lights=bool(lights))
        try:
            return self._transport.call("ClearScene", request).revision
        except Unimplemented as e:
            if e.message:
                raise
        # An older server: node by node, inside one group.
        with self._group("Clear scene"):
            parents = [DISTANCE_FIELD_ID] + ([LIGHTING_ID] if lights else [])
            for pid in parents:
                for child in self._handle(pid).data().children:
                    self._handle(child).delete(subtree=True)
        return self.revision


# -- one method per node kind ---------------------------------------------------------

def _kind_doc(info: KindInfo) -> str:
    exact = "exact" if info.exact else (
        f"exact while {info.exact_param} is 1" if info.exact_param else "a bound")
    lines = []
    if info.takes_children:
        lines.append(f"Wraps ``children`` (Nodes or ids, {info.children_text()}) in a new "
                     f"{info.display_name} ({info.category}; {exact}; {info.equation}).")
        lines.append("The new node takes the place of the first child.")
    else:
        where = "Lighting" if info.category == "light" else "Distance Field"
        lines.append(f"Adds a {info.display_name} ({info.category}; {exact}; "
                     f"{info.equation}); by default the last child of {where}.")
    lines.append("")
    if info.params:
        lines.append("Parameters (omitted ones take their defaults):")
        for p in info.params.values():
            lines.append(f"    {p.describe()}")
    else:
        lines.append("No parameters.")
    lines.append("")
    lines.append("name: the node's name (default \"<Display> <n>\"); parent, index: where "
                 "it goes (index -1 = last).")
    lines.append("Returns the new dfm.Node.")
    return "\n".join(lines)


def _make_kind_method(info: KindInfo):
    kind = info.name
    if info.takes_children:
        def method(self, *children, name=None, parent=None, index=-1, **params):
            return self.add(kind, *children, name=name, parent=parent, index=index, **params)
        sig = [inspect.Parameter("self", inspect.Parameter.POSITIONAL_OR_KEYWORD),
               inspect.Parameter("children", inspect.Parameter.VAR_POSITIONAL)]
    else:
        def method(self, *, name=None, parent=None, index=-1, **params):
            return self.add(kind, name=name, parent=parent, index=index, **params)
        sig = [inspect.Parameter("self", inspect.Parameter.POSITIONAL_OR_KEYWORD)]
    kw = inspect.Parameter.KEYWORD_ONLY
    sig += [inspect.Parameter(p.name, kw, default=p.default) for p in info.params.values()]
    sig += [inspect.Parameter("name", kw, default=None),
            inspect.Parameter("parent", kw, default=None),
            inspect.Parameter("index", kw, default=-1)]
    method.__name__ = kind
    method.__qualname__ = f"Scene.{kind}"
    method.__doc__ = _kind_doc(info)
    method.__signature__ = inspect.Signature(sig, return_annotation=Node)
    return method


def scene_class(catalogue: Iterable[KindInfo]) -> type:
    """A subclass of :class:`Scene` with one method per addable kind of ``catalogue``."""
    methods = {}
    for info in catalogue:
        if info.addable and not hasattr(Scene, info.name) and info.name.isidentifier():
            methods[info.name] = _make_kind_method(info)
    doc = (Scene.__doc__ or "") + "\nKinds of this server: " + ", ".join(methods) + "."
    return type("Scene", (Scene,), {"__doc__": doc, "__module__": Scene.__module__,
                                    **methods})


__all__ = ["Node", "NodeSnapshot", "Scene", "SceneData", "axis_angle_quat", "node_id"]

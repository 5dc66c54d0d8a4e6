"""The node catalogue as the server serves it (GetCatalogue)."""

from typing import Dict, List, Optional

from dfm._stubs import pb
from dfm._values import Value, components, python_value

_COMPONENTS = {"float": 1, "int": 1, "bool": 1, "vec3": 3, "color": 3, "quat": 4}


class ParamInfo:
    """One parameter of a node kind (or a render setting): ``name``, ``type`` (float, int,
    bool, vec3, color, quat), ``components``, ``default``, inclusive ``min``/``max`` of
    every component, ``doc``."""

    def __init__(self, spec: "pb.ParamSpec"):
        self.name: str = spec.name
        self.type: str = spec.type
        self.components: int = _COMPONENTS.get(spec.type, max(1, len(spec.default_value)))
        # float32 defaults, shown and compared as the decimal they were written as
        default = [float(f"{v:.7g}") for v in spec.default_value][:self.components]
        default += [0.0] * (self.components - len(default))
        self.default: Value = python_value(default)
        self.min: float = spec.min
        self.max: float = spec.max
        self.doc: str = spec.doc

    def encode(self, value, owner: str) -> List[float]:
        """``value`` as the list of floats the proto carries; TypeError/ValueError when it
        has the wrong type or number of components (ranges are the server's to check)."""
        if self.type == "bool" and isinstance(value, bool):
            return [1.0 if value else 0.0]
        return components(value, self.components, f"{owner} parameter {self.name!r}")

    def describe(self) -> str:
        """One line: name, type, default, range and doc."""
        return (f"{self.name} ({self.type}, default {_fmt(self.default)}, "
                f"range [{self.min:g}, {self.max:g}]): {self.doc}")

    def __repr__(self) -> str:
        return f"ParamInfo({self.describe()})"


def _fmt(value: Value) -> str:
    if isinstance(value, tuple):
        return "(" + ", ".join(f"{v:g}" for v in value) + ")"
    return f"{value:g}"


_CATEGORY_NAMES = {
    pb.NODE_CATEGORY_ROOT: "root",
    pb.NODE_CATEGORY_DISTANCE_FIELD: "distance_field",
    pb.NODE_CATEGORY_LIGHTING: "lighting",
    pb.NODE_CATEGORY_PRIMITIVE: "primitive",
    pb.NODE_CATEGORY_TRANSFORM: "transform",
    pb.NODE_CATEGORY_OPERATOR: "operator",
    pb.NODE_CATEGORY_LIGHT: "light",
    pb.NODE_CATEGORY_MATERIAL: "material",
}


class KindInfo:
    """One node kind: ``name`` ("sphere"), ``display_name``, ``category`` (primitive,
    transform, operator, light, root, distance_field, lighting), ``params`` (name →
    :class:`ParamInfo`, catalogue order), ``min_children``/``max_children`` (-1:
    unlimited), ``exact``, ``exact_param``, ``lipschitz``, ``equation``, ``number`` (the
    NodeKind enum value)."""

    def __init__(self, spec: "pb.KindSpec"):
        self.number: int = spec.kind
        self.name: str = spec.name
        self.display_name: str = spec.display_name
        self.category: str = _CATEGORY_NAMES.get(spec.category, "unspecified")
        self.params: Dict[str, ParamInfo] = {p.name: ParamInfo(p) for p in spec.params}
        self.min_children: int = spec.min_children
        self.max_children: int = spec.max_children
        self.exact: bool = spec.exact
        self.exact_param: str = spec.exact_param
        self.lipschitz: float = spec.lipschitz
        self.equation: str = spec.equation

    @property
    def addable(self) -> bool:
        """False for the three fixed nodes (root, Distance Field, Lighting)."""
        return self.category not in ("root", "distance_field", "lighting", "unspecified")

    @property
    def takes_children(self) -> bool:
        return self.max_children != 0

    def encode_params(self, params: dict) -> List["pb.Param"]:
        """``{name: value}`` as ``dfm.v1.Param`` messages; ValueError for a name the kind
        does not have."""
        out = []
        for name, value in params.items():
            info = self.params.get(name)
            if info is None:
                known = ", ".join(self.params) or "none"
                raise ValueError(f"{self.name} has no parameter {name!r} (its parameters: "
                                 f"{known})")
            out.append(pb.Param(name=name, value=info.encode(value, self.name)))
        return out

    def children_text(self) -> str:
        if self.max_children == 0:
            return "no children"
        if self.max_children < 0:
            return f"at least {self.min_children} child(ren)"
        if self.min_children == self.max_children:
            return f"exactly {self.min_children} child(ren)"
        return f"{self.min_children} to {self.max_children} children"

    def __repr__(self) -> str:
        return f"KindInfo({self.name!r}, {self.category}, params={list(self.params)})"


class Catalogue(dict):
    """The node catalogue: a dict kind name → :class:`KindInfo`, in catalogue order, plus
    ``render_settings`` (name → :class:`ParamInfo`) and ``by_number`` (NodeKind → info)."""

    def __init__(self, message: "pb.Catalogue"):
        super().__init__((k.name, KindInfo(k)) for k in message.kinds)
        self.render_settings: Dict[str, ParamInfo] = {
            p.name: ParamInfo(p) for p in message.render_settings}
        self.by_number: Dict[int, KindInfo] = {k.number: k for k in self.values()}
        self.message = message

    def kind(self, name: str) -> KindInfo:
        """The kind called ``name``; ValueError naming the known kinds otherwise."""
        if not isinstance(name, str):
            raise TypeError(f"a node kind is a string such as 'sphere', got {name!r}")
        info = self.get(name)
        if info is None:
            known = ", ".join(k for k, v in self.items() if v.addable)
            raise ValueError(f"unknown node kind {name!r} (known kinds: {known})")
        return info

    def encode_render_settings(self, settings: dict) -> List["pb.Param"]:
        out = []
        for name, value in settings.items():
            info = self.render_settings.get(name)
            if info is None:
                known = ", ".join(self.render_settings)
                raise ValueError(f"unknown render setting {name!r} (known: {known})")
            out.append(pb.Param(name=name, value=info.encode(value, "render setting")))
        return out


def kind_name_of(node: "pb.Node", catalogue: Optional[Catalogue] = None) -> str:
    """The catalogue name of a ``dfm.v1.Node``'s kind."""
    if node.kind_name:
        return node.kind_name
    if catalogue is not None and node.kind in catalogue.by_number:
        return catalogue.by_number[node.kind].name
    return pb.NodeKind.Name(node.kind).replace("NODE_KIND_", "").lower()


__all__ = ["Catalogue", "KindInfo", "ParamInfo", "kind_name_of"]

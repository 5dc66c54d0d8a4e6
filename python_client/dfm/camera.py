"""Cameras: perspective (eye, target, up, vertical field of view) or orthographic."""

from typing import Iterable, Optional, Sequence, Tuple

from dfm._stubs import pb
from dfm._values import vec3

Vec3 = Tuple[float, float, float]


class Camera:
    """A camera looking from ``eye`` at ``target`` (thesis §5.3.1).

    >>> cam = dfm.Camera(eye=(0, 2, 6), target=(0, 0.5, 0), fov_y=40)
    >>> top = dfm.Camera.orthographic(eye=(0, 10, 0), target=(0, 0, 0), up=(0, 0, -1),
    ...                               height=8)

    ``fov_y`` is the vertical field of view in degrees (perspective); ``height`` the world
    units from the bottom to the top of the image (orthographic).
    """

    PERSPECTIVE = "perspective"
    ORTHOGRAPHIC = "orthographic"

    def __init__(self, eye: Iterable[float], target: Iterable[float],
                 up: Iterable[float] = (0, 1, 0), fov_y: float = 45.0, *,
                 projection: str = "perspective", height: float = 6.0, name: str = ""):
        self.eye: Vec3 = vec3(eye, "eye")
        self.target: Vec3 = vec3(target, "target")
        self.up: Vec3 = vec3(up, "up")
        self.fov_y = float(fov_y)
        projection = str(projection).lower()
        if projection not in (self.PERSPECTIVE, self.ORTHOGRAPHIC):
            raise ValueError(f"projection must be 'perspective' or 'orthographic', "
                             f"got {projection!r}")
        self.projection = projection
        self.height = float(height)
        self.name = str(name)

    @classmethod
    def orthographic(cls, eye: Iterable[float], target: Iterable[float],
                     up: Iterable[float] = (0, 1, 0), height: float = 6.0, *,
                     name: str = "") -> "Camera":
        """An orthographic camera (fixed direction ``target - eye``), ``height`` world
        units from the bottom to the top of the image."""
        return cls(eye, target, up, projection=cls.ORTHOGRAPHIC, height=height, name=name)

    @property
    def ortho_height(self) -> float:
        """Alias of ``height`` (the proto's name)."""
        return self.height

    def to_proto(self) -> "pb.Camera":
        """The ``dfm.v1.Camera`` message."""
        c = pb.Camera(name=self.name, fov_y=self.fov_y, ortho_height=self.height)
        c.eye.x, c.eye.y, c.eye.z = self.eye
        c.target.x, c.target.y, c.target.z = self.target
        c.up.x, c.up.y, c.up.z = self.up
        c.projection = (pb.Camera.ORTHOGRAPHIC if self.projection == self.ORTHOGRAPHIC
                        else pb.Camera.PERSPECTIVE)
        return c

    @classmethod
    def from_proto(cls, c: "pb.Camera") -> "Camera":
        """A :class:`Camera` from a ``dfm.v1.Camera`` message (proto defaults applied)."""
        up = (c.up.x, c.up.y, c.up.z) if c.HasField("up") else (0, 1, 0)
        if up == (0, 0, 0):
            up = (0, 1, 0)
        return cls((c.eye.x, c.eye.y, c.eye.z), (c.target.x, c.target.y, c.target.z), up,
                   c.fov_y or 45.0,
                   projection=(cls.ORTHOGRAPHIC if c.projection == pb.Camera.ORTHOGRAPHIC
                               else cls.PERSPECTIVE),
                   height=c.ortho_height or 6.0, name=c.name)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Camera):
            return NotImplemented
        return (self.eye, self.target, self.up, self.projection, self.name) == (
            other.eye, other.target, other.up, other.projection, other.name) and (
            self.fov_y == other.fov_y if self.projection == self.PERSPECTIVE
            else self.height == other.height)

    def __repr__(self) -> str:
        name = f", name={self.name!r}" if self.name else ""
        if self.projection == self.ORTHOGRAPHIC:
            return (f"Camera.orthographic(eye={_fmt(self.eye)}, target={_fmt(self.target)}, "
                    f"up={_fmt(self.up)}, height={self.height:g}{name})")
        return (f"Camera(eye={_fmt(self.eye)}, target={_fmt(self.target)}, "
                f"up={_fmt(self.up)}, fov_y={self.fov_y:g}{name})")


def _fmt(v: Sequence[float]) -> str:
    return "(" + ", ".join(f"{x:g}" for x in v) + ")"


def camera_proto(camera: Optional[Camera]) -> Optional["pb.Camera"]:
    """``camera.to_proto()``, accepting a ready ``dfm.v1.Camera`` or None."""
    if camera is None:
        return None
    if isinstance(camera, Camera):
        return camera.to_proto()
    if isinstance(camera, pb.Camera):
        return camera
    raise TypeError(f"camera must be a dfm.Camera, got {type(camera).__name__}")

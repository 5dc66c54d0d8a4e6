"""Distance analysis (thesis §5.10): the scene's distance on a slice plane."""

import io
from typing import Optional, Sequence

import numpy as np

from dfm._stubs import pb

_TRANSFERS = {None: pb.SliceRequest.TRANSFER_NONE, "none": pb.SliceRequest.TRANSFER_NONE,
              "isocontours": pb.SliceRequest.ISOCONTOURS,
              "inside_outside": pb.SliceRequest.INSIDE_OUTSIDE,
              "stepped": pb.SliceRequest.STEPPED}


class Slice:
    """A slice's distances (``distances``: H×W float32, top row first), where it was
    taken (``origin``, ``u``, ``v``: the plane spans origin ± u ± v), ``points`` (H×W×3
    sample positions), the transfer function's ``image`` (H×W×3 uint8, or None) and the
    scene ``revision``."""

    def __init__(self, msg, origin, u, v, transfer):
        self.width, self.height = msg.width, msg.height
        self.distances = np.asarray(msg.distances, dtype=np.float32).reshape(msg.height, msg.width)
        self.origin, self.u, self.v = (np.asarray(x, dtype=np.float32) for x in (origin, u, v))
        self.transfer = transfer
        self.revision = msg.scene_revision
        self.png: bytes = bytes(msg.png)
        self.image: Optional[np.ndarray] = None
        if self.png:
            from PIL import Image
            self.image = np.asarray(Image.open(io.BytesIO(self.png)).convert("RGB"))

    @property
    def points(self) -> np.ndarray:
        """The sample positions, H×W×3, as the server placed them."""
        a = 2.0 * (np.arange(self.width) + 0.5) / self.width - 1.0
        b = 1.0 - 2.0 * (np.arange(self.height) + 0.5) / self.height
        return (self.origin + a[None, :, None] * self.u + b[:, None, None] * self.v).astype(np.float32)

    def save_png(self, path: str) -> None:
        """Writes the transfer function's image (ValueError without one)."""
        if not self.png:
            raise ValueError("this slice was taken without a transfer function")
        with open(path, "wb") as f:
            f.write(self.png)

    def save_matrix(self, path: str) -> None:
        """Writes the raw distances as a text matrix, one row per line, that gnuplot plots
        with ``plot 'FILE' matrix with image`` (Fig. 5.19)."""
        np.savetxt(path, self.distances, fmt="%.6g")

    def _repr_png_(self) -> Optional[bytes]:
        return self.png or None

    def __repr__(self) -> str:
        return (f"<dfm.Slice {self.width}x{self.height} transfer={self.transfer} "
                f"d in [{self.distances.min():.3g}, {self.distances.max():.3g}]>")


def slice_request(origin: Sequence[float], u: Sequence[float], v: Sequence[float],
                  width: int, height: int, transfer: Optional[str], contour_spacing: float,
                  range_: float) -> "pb.SliceRequest":
    if transfer not in _TRANSFERS:
        raise ValueError(f"unknown transfer {transfer!r}; known: isocontours, "
                         "inside_outside, stepped, None")
    vec = [np.asarray(x, dtype=float).reshape(-1) for x in (origin, u, v)]
    if any(x.shape != (3,) for x in vec):
        raise ValueError("origin, u and v must be 3-vectors")
    o, uu, vv = (pb.Vec3(x=float(x[0]), y=float(x[1]), z=float(x[2])) for x in vec)
    return pb.SliceRequest(origin=o, u=uu, v=vv, width=int(width), height=int(height),
                           transfer=_TRANSFERS[transfer], contour_spacing=float(contour_spacing),
                           range=float(range_))

"""Conversions between Python values and the proto's lists of floats."""

import numbers
from typing import Iterable, List, Sequence, Tuple, Union

import numpy as np

Value = Union[float, Tuple[float, ...]]


def _is_number(x) -> bool:
    return isinstance(x, (numbers.Real, np.number, np.bool_)) and not isinstance(x, complex)


def components(value, count: int, what: str) -> List[float]:
    """``value`` as a list of ``count`` floats: a number when ``count`` is 1 (a
    one-element sequence is accepted too), else a sequence or array of ``count`` numbers.

    Raises TypeError for values that are not numbers, ValueError for a wrong count.
    """
    if isinstance(value, (str, bytes)):
        raise TypeError(f"{what} must be {_expected(count)}, got {type(value).__name__} "
                        f"{value!r}")
    if _is_number(value):
        if count != 1:
            raise ValueError(f"{what} needs {count} components ({_expected(count)}), "
                             f"got the single number {value!r}")
        return [float(value)]
    if isinstance(value, np.ndarray):
        if value.dtype.kind not in "biuf":
            raise TypeError(f"{what} must be {_expected(count)}, got an array of "
                            f"{value.dtype}")
        flat = value.reshape(-1)
        if flat.size != count:
            raise ValueError(f"{what} needs {count} component(s) ({_expected(count)}), "
                             f"got an array of shape {value.shape}")
        return [float(x) for x in flat]
    try:
        items = list(value)
    except TypeError:
        raise TypeError(f"{what} must be {_expected(count)}, got {type(value).__name__} "
                        f"{value!r}") from None
    if len(items) != count:
        raise ValueError(f"{what} needs {count} component(s) ({_expected(count)}), got "
                         f"{len(items)}: {value!r}")
    for x in items:
        if not _is_number(x):
            raise TypeError(f"{what} must be {_expected(count)}, got the element "
                            f"{x!r} ({type(x).__name__})")
    return [float(x) for x in items]


def _expected(count: int) -> str:
    return "a number" if count == 1 else f"a sequence of {count} numbers"


def vec3(value: Iterable[float], what: str = "value") -> Tuple[float, float, float]:
    """Three floats from a 3-sequence or array."""
    x, y, z = components(value, 3, what)
    return (x, y, z)


def python_value(values: Sequence[float]) -> Value:
    """A float for one component, else a tuple of floats."""
    if len(values) == 1:
        return float(values[0])
    return tuple(float(v) for v in values)


def params_dict(params) -> dict:
    """{name: float or tuple} from repeated ``dfm.v1.Param``."""
    return {p.name: python_value(p.value) for p in params}

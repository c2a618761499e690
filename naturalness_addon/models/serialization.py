"""Models as dictionaries of plain numeric arrays (for .npz files loaded with allow_pickle=False).

Every model writes ``kind`` (a unicode string array) and ``schema_version`` beside its parameters. Reading
checks names, dtypes, shapes and finiteness before anything is used, so a corrupted or foreign file gives a
clear ``ModelFormatError`` rather than a model that scores nonsense.
"""
from __future__ import annotations

from typing import Mapping

import numpy as np

from ..core.errors import NaturalnessError

#: Bumped when the arrays a model writes change meaning or shape.
SCHEMA_VERSION = 1


class ModelFormatError(NaturalnessError, ValueError):
    """Arrays that do not describe a model of the expected kind and schema."""


def header(kind: str) -> dict[str, np.ndarray]:
    return {"kind": np.array(kind), "schema_version": np.array(SCHEMA_VERSION, dtype=np.int64)}


def read_kind(arrays: Mapping[str, np.ndarray]) -> str:
    """The ``kind`` string of ``arrays`` (checked to be a plain string array)."""
    if not isinstance(arrays, Mapping) and not hasattr(arrays, "keys"):
        raise ModelFormatError(f"expected a mapping of name to array, found {type(arrays).__name__}")
    if "kind" not in arrays:
        raise ModelFormatError(f"expected a 'kind' array naming the model, found only {sorted(arrays.keys())}")
    kind = np.asarray(arrays["kind"])
    if kind.dtype.kind != "U" or kind.shape != ():
        raise ModelFormatError(f"expected 'kind' to be a scalar unicode string array, found dtype {kind.dtype} "
                               f"shape {kind.shape}")
    return str(kind)


def check_header(arrays: Mapping[str, np.ndarray], kind: str) -> None:
    found = read_kind(arrays)
    if found != kind:
        raise ModelFormatError(f"expected a model of kind {kind!r}, found kind {found!r}")
    version = integer(arrays, "schema_version")
    if version != SCHEMA_VERSION:
        raise ModelFormatError(f"expected schema_version {SCHEMA_VERSION} for {kind!r}, found {version}")


def array(arrays: Mapping[str, np.ndarray], name: str, shape: tuple, *, positive: bool = False,
          nonnegative: bool = False) -> np.ndarray:
    """``arrays[name]`` as float64, checked: numeric (never object), the given shape (None = any), finite."""
    if name not in arrays:
        raise ModelFormatError(f"expected an array named {name!r}, found only {sorted(arrays.keys())}")
    value = np.asarray(arrays[name])
    if value.dtype.kind not in "fiu":
        raise ModelFormatError(f"expected {name!r} to be a numeric array, found dtype {value.dtype}")
    if value.ndim != len(shape) or any(want is not None and want != got for want, got in zip(shape, value.shape)):
        want = "(" + ", ".join("any" if s is None else str(s) for s in shape) + ")"
        raise ModelFormatError(f"expected {name!r} of shape {want}, found {value.shape}")
    value = value.astype(np.float64)
    if not np.all(np.isfinite(value)):
        raise ModelFormatError(f"expected finite values in {name!r}, found {int(np.sum(~np.isfinite(value)))} "
                               "NaN or infinite")
    if positive and not np.all(value > 0):
        raise ModelFormatError(f"expected positive values in {name!r}, found minimum {value.min()!r}")
    if nonnegative and not np.all(value >= 0):
        raise ModelFormatError(f"expected non-negative values in {name!r}, found minimum {value.min()!r}")
    return value


def integer(arrays: Mapping[str, np.ndarray], name: str, *, minimum: int | None = None) -> int:
    if name not in arrays:
        raise ModelFormatError(f"expected an array named {name!r}, found only {sorted(arrays.keys())}")
    value = np.asarray(arrays[name])
    if value.dtype.kind not in "iu" or value.shape != ():
        raise ModelFormatError(f"expected {name!r} to be a scalar integer, found dtype {value.dtype} "
                               f"shape {value.shape}")
    if minimum is not None and int(value) < minimum:
        raise ModelFormatError(f"expected {name!r} >= {minimum}, found {int(value)}")
    return int(value)


def number(arrays: Mapping[str, np.ndarray], name: str, *, minimum: float | None = None,
           above: float | None = None, maximum: float | None = None, default: float | None = None) -> float:
    """A scalar float between ``minimum`` (inclusive) or ``above`` (exclusive) and ``maximum`` (inclusive);
    ``default`` when the file has no such array (one written before it was recorded), if given."""
    if name not in arrays:
        if default is not None:
            return float(default)
        raise ModelFormatError(f"expected an array named {name!r}, found only {sorted(arrays.keys())}")
    value = np.asarray(arrays[name])
    bounds = [f">= {minimum:g}" if minimum is not None else "", f"> {above:g}" if above is not None else "",
              f"<= {maximum:g}" if maximum is not None else ""]
    ok = (value.shape == () and value.dtype.kind == "f" and bool(np.isfinite(value))
          and (minimum is None or value >= minimum) and (above is None or value > above)
          and (maximum is None or value <= maximum))
    if not ok:
        within = " and ".join(b for b in bounds if b)
        raise ModelFormatError(f"expected {name!r} to be one finite number{' ' + within if within else ''}, "
                               f"found {value!r}")
    return float(value)


def distribution(arrays: Mapping[str, np.ndarray], name: str, shape: tuple) -> np.ndarray:
    """Probabilities along the last axis: non-negative, summing to 1 (to 1e-6)."""
    value = array(arrays, name, shape, nonnegative=True)
    sums = value.sum(axis=-1)
    if not np.allclose(sums, 1.0, rtol=0, atol=1e-6):
        worst = float(np.max(np.abs(sums - 1.0)))
        raise ModelFormatError(f"expected {name!r} to sum to 1 along its last axis, found a deviation of {worst:g}")
    return value

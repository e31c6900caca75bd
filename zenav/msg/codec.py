"""msgpack codec for zenav messages.

Wire format: one msgpack map ``{"_v": SCHEMA_VERSION, "_t": <type tag>, <field>: <value>, ...}``.
numpy arrays travel as ``{"dtype": "<f4", "shape": [n, ...], "data": <raw little-endian bytes>}``.

Decoding validates everything the message's field specs say (type, dtype, shape, finiteness,
ranges); any problem raises :class:`~zenav.errors.DecodeError` naming the field, and nothing else
escapes.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, TypeVar

import msgpack
import numpy as np

from zenav.errors import DecodeError

#: Bumped whenever a message's fields change incompatibly.
SCHEMA_VERSION = 1

#: Largest payload accepted (bytes); far above a 1080-beam scan or a 4 x 64 x 64 LOMap stack.
MAX_PAYLOAD = 16 * 1024 * 1024

M = TypeVar("M", bound="Message")


@dataclass(frozen=True)
class Spec:
    """How one field is encoded and validated.

    kind: "float" | "int" | "bool" | "str" | "array".
    lo, hi: inclusive bounds (numbers and array elements).
    finite: floats must be finite (arrays: see ``allow_nan`` / ``allow_inf``).
    choices: allowed values of a str field.
    dtype, shape: arrays; a ``None`` in ``shape`` is any size.
    optional: ``None`` is allowed.
    """

    kind: str
    lo: float | None = None
    hi: float | None = None
    finite: bool = True
    choices: tuple[str, ...] | None = None
    dtype: str | None = None
    shape: tuple[int | None, ...] | None = None
    allow_nan: bool = False
    allow_inf: bool = False
    optional: bool = False


def _f(spec: Spec, default: Any = dataclasses.MISSING) -> Any:
    if default is dataclasses.MISSING:
        return dataclasses.field(metadata={"spec": spec})
    return dataclasses.field(default=default, metadata={"spec": spec})


def real(
    lo: float | None = None, hi: float | None = None, default: Any = dataclasses.MISSING
) -> Any:
    """A finite float field with optional inclusive bounds."""
    return _f(Spec("float", lo, hi), default)


def angle(default: Any = dataclasses.MISSING) -> Any:
    """A finite angle in radians with |a| <= pi."""
    return _f(Spec("float", -math.pi, math.pi), default)


def integer(
    lo: int | None = None, hi: int | None = None, default: Any = dataclasses.MISSING
) -> Any:
    """An integer field with optional inclusive bounds."""
    return _f(Spec("int", lo, hi), default)


def optional_integer(lo: int | None = None, hi: int | None = None) -> Any:
    """An integer field that may be None (None = "use the default")."""
    return _f(Spec("int", lo, hi, optional=True), None)


def optional_real(lo: float | None = None, hi: float | None = None) -> Any:
    """A float field that may be None."""
    return _f(Spec("float", lo, hi, optional=True), None)


def boolean(default: Any = dataclasses.MISSING) -> Any:
    """A bool field."""
    return _f(Spec("bool"), default)


def text(choices: tuple[str, ...] | None = None, default: Any = dataclasses.MISSING) -> Any:
    """A str field, optionally restricted to ``choices``."""
    return _f(Spec("str", choices=choices), default)


def array(
    dtype: str,
    shape: tuple[int | None, ...],
    lo: float | None = None,
    hi: float | None = None,
    allow_nan: bool = False,
    allow_inf: bool = False,
    zeros: bool = False,
) -> Any:
    """A numpy array field of fixed dtype and (partly) fixed shape.

    ``zeros=True`` gives the field a default: zeros of the shape (None dims as 0).
    """
    spec = Spec(
        "array",
        lo,
        hi,
        dtype=np.dtype(dtype).newbyteorder("<").str,
        shape=shape,
        allow_nan=allow_nan,
        allow_inf=allow_inf,
    )
    if zeros:
        shp = tuple(0 if n is None else n for n in shape)
        return dataclasses.field(
            default_factory=lambda: np.zeros(shp, dtype=dtype), metadata={"spec": spec}
        )
    return dataclasses.field(metadata={"spec": spec})


_REGISTRY: dict[str, type[Message]] = {}


_SPECS: dict[type, dict[str, Spec]] = {}


def _specs(cls: type) -> dict[str, Spec]:
    """Each field's spec by name, in declaration order (looked up once per message type)."""
    got = _SPECS.get(cls)
    if got is None:
        got = _SPECS[cls] = {f.name: f.metadata["spec"] for f in dataclasses.fields(cls)}
    return got


class Message:
    """Base of every bus payload. Subclasses are frozen dataclasses with field specs.

    ``TAG`` names the type on the wire. Instances are validated on construction, so a message
    that exists is a valid one.
    """

    TAG: ClassVar[str] = ""

    def __init_subclass__(cls, **kw: Any) -> None:
        super().__init_subclass__(**kw)
        if cls.TAG:
            if cls.TAG in _REGISTRY:
                raise TypeError(f"duplicate message tag {cls.TAG!r}")
            _REGISTRY[cls.TAG] = cls

    def __post_init__(self) -> None:
        for name, spec in _specs(type(self)).items():
            object.__setattr__(self, name, _check(spec, getattr(self, name), name, self.TAG))

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            a, b = getattr(self, f.name), getattr(other, f.name)
            if isinstance(a, np.ndarray):
                if not (
                    a.shape == b.shape
                    and a.dtype == b.dtype
                    and np.array_equal(a, b, equal_nan=True)
                ):
                    return False
            elif a != b:
                return False
        return True

    __hash__ = None  # type: ignore[assignment]

    def replace(self: M, **changes: Any) -> M:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)  # type: ignore[type-var]


def _check(spec: Spec, v: Any, name: str, tag: str) -> Any:
    """Validate and normalise one field value; raise DecodeError naming the field."""

    def bad(reason: str) -> DecodeError:
        return DecodeError(name, reason, tag)

    if v is None:
        if spec.optional:
            return None
        raise bad("missing value")
    k = spec.kind
    if k == "float":
        if isinstance(v, bool) or not isinstance(v, int | float | np.floating | np.integer):
            raise bad(f"expected a number, got {type(v).__name__}")
        v = float(v)
        if not math.isfinite(v):
            raise bad(f"not finite ({v})")
        if spec.lo is not None and v < spec.lo:
            raise bad(f"{v} below minimum {spec.lo}")
        if spec.hi is not None and v > spec.hi:
            raise bad(f"{v} above maximum {spec.hi}")
        return v
    if k == "int":
        if isinstance(v, bool) or not isinstance(v, int | np.integer):
            raise bad(f"expected an integer, got {type(v).__name__}")
        v = int(v)
        if not -(2**63) <= v < 2**63:
            raise bad("integer out of 64-bit range")
        if spec.lo is not None and v < spec.lo:
            raise bad(f"{v} below minimum {spec.lo}")
        if spec.hi is not None and v > spec.hi:
            raise bad(f"{v} above maximum {spec.hi}")
        return v
    if k == "bool":
        if not isinstance(v, bool | np.bool_):
            raise bad(f"expected a bool, got {type(v).__name__}")
        return bool(v)
    if k == "str":
        if not isinstance(v, str):
            raise bad(f"expected a string, got {type(v).__name__}")
        if spec.choices is not None and v not in spec.choices:
            raise bad(f"{v!r} not one of {list(spec.choices)}")
        return v
    if k == "array":
        return _check_array(spec, v, bad)
    raise bad(f"unknown spec kind {k}")


def _check_array(spec: Spec, v: Any, bad: Callable[[str], DecodeError]) -> np.ndarray:
    if not isinstance(v, np.ndarray):
        raise bad(f"expected an array, got {type(v).__name__}")
    want = np.dtype(spec.dtype)
    if v.dtype.kind != want.kind or v.dtype.itemsize != want.itemsize:
        raise bad(f"dtype {v.dtype.str}, expected {want.str}")
    assert spec.shape is not None
    if v.ndim != len(spec.shape) or any(
        s is not None and s != n for s, n in zip(spec.shape, v.shape, strict=True)
    ):
        shape = tuple("*" if s is None else s for s in spec.shape)
        raise bad(f"shape {v.shape}, expected {shape}")
    a = np.ascontiguousarray(v, dtype=want.newbyteorder("="))
    if a.size:
        # two reductions decide every check (each whole-array pass costs a waking service
        # several microseconds: messages are checked on every hop of every tick). min/max
        # propagate NaN, fmin/fmax skip it (NaN only when every element is)
        lo, hi = (np.fmin, np.fmax) if spec.allow_nan else (np.minimum, np.maximum)
        mn, mx = lo.reduce(a, axis=None), hi.reduce(a, axis=None)
        if a.dtype.kind == "f":
            if not spec.allow_nan and math.isnan(mn):
                raise bad("contains NaN")
            if not spec.allow_inf and (mn == -math.inf or mx == math.inf):
                raise bad("contains inf")
        if spec.lo is not None and mn < spec.lo:
            raise bad(f"element {mn} below minimum {spec.lo}")
        if spec.hi is not None and mx > spec.hi:
            raise bad(f"element {mx} above maximum {spec.hi}")
    a.setflags(write=False)
    return a


def _enc(v: Any) -> Any:
    if isinstance(v, np.ndarray):
        a = np.ascontiguousarray(v, dtype=v.dtype.newbyteorder("<"))
        return {"dtype": a.dtype.str, "shape": list(a.shape), "data": a.tobytes()}
    return v


def encode(msg: Message) -> bytes:
    """Serialise a message to bytes."""
    d: dict[str, Any] = {"_v": SCHEMA_VERSION, "_t": msg.TAG}
    for name in _specs(type(msg)):
        d[name] = _enc(getattr(msg, name))
    return msgpack.packb(d, use_bin_type=True)


def _dec_array(spec: Spec, v: Any, name: str, tag: str) -> np.ndarray:
    if not isinstance(v, Mapping) or set(v) != {"dtype", "shape", "data"}:
        raise DecodeError(name, "expected an array map {dtype, shape, data}", tag)
    dt, shape, data = v["dtype"], v["shape"], v["data"]
    if dt != spec.dtype:
        raise DecodeError(name, f"dtype {dt!r}, expected {spec.dtype!r}", tag)
    if not isinstance(shape, list) or not all(
        isinstance(n, int) and not isinstance(n, bool) and 0 <= n < 2**31 for n in shape
    ):
        raise DecodeError(name, "shape must be a list of non-negative integers", tag)
    if not isinstance(data, bytes):
        raise DecodeError(name, "data must be bytes", tag)
    want = np.dtype(dt)
    count = math.prod(shape)
    if count * want.itemsize != len(data):
        raise DecodeError(name, f"{len(data)} bytes do not fill shape {shape} of {dt}", tag)
    return np.frombuffer(data, dtype=want).reshape(shape)


def decode(data: bytes | bytearray | memoryview, cls: type[M]) -> M:
    """Parse and validate bytes as a message of type ``cls``.

    Raises:
        DecodeError: for anything that is not a valid ``cls`` payload (names the field).
    """
    tag = cls.TAG
    if len(data) > MAX_PAYLOAD:
        raise DecodeError("", f"payload of {len(data)} bytes exceeds {MAX_PAYLOAD}", tag)
    try:
        d = msgpack.unpackb(bytes(data), raw=False, strict_map_key=True, use_list=True)
    except Exception as e:  # msgpack raises several unrelated types on garbage
        raise DecodeError("", f"not msgpack ({type(e).__name__})", tag) from None
    if not isinstance(d, dict):
        raise DecodeError("", f"expected a map, got {type(d).__name__}", tag)
    if d.get("_t") != tag:
        raise DecodeError("_t", f"type tag {d.get('_t')!r}, expected {tag!r}", tag)
    if d.get("_v") != SCHEMA_VERSION:
        raise DecodeError("_v", f"schema version {d.get('_v')!r}, expected {SCHEMA_VERSION}", tag)
    fields = _specs(cls)
    extra = sorted(str(k) for k in d if k not in fields and k not in ("_t", "_v"))
    if extra:
        raise DecodeError(extra[0], "unknown field", tag)
    kwargs: dict[str, Any] = {}
    for name, spec in fields.items():
        if name not in d:
            if spec.optional:
                kwargs[name] = None
                continue
            raise DecodeError(name, "missing", tag)
        v = d[name]
        if spec.kind == "array":
            v = _dec_array(spec, v, name, tag)
        kwargs[name] = v
    try:
        return cls(**kwargs)
    except DecodeError:
        raise
    except Exception as e:  # defensive: a validator bug must still surface as DecodeError
        raise DecodeError("", f"{type(e).__name__}: {e}", tag) from None


def message_types() -> dict[str, type[Message]]:
    """Every registered message type by tag."""
    return dict(_REGISTRY)

"""Codec: every message round-trips; garbage and mutated payloads raise DecodeError only."""

from __future__ import annotations

import contextlib
import dataclasses
import math

import msgpack
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from zenav.errors import DecodeError
from zenav.msg import Odom, Scan, decode, encode, message_types
from zenav.msg.codec import Spec

TYPES = sorted(message_types().items())


def _num(spec: Spec) -> st.SearchStrategy:
    lo = -1e6 if spec.lo is None else spec.lo
    hi = 1e6 if spec.hi is None else spec.hi
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


def strategy_for(spec: Spec) -> st.SearchStrategy:
    if spec.kind == "float":
        s = _num(spec)
    elif spec.kind == "int":
        s = st.integers(
            int(-(2**40) if spec.lo is None else spec.lo),
            int(2**40 if spec.hi is None else spec.hi),
        )
    elif spec.kind == "bool":
        s = st.booleans()
    elif spec.kind == "str":
        s = st.sampled_from(spec.choices) if spec.choices else st.text(max_size=40)
    else:
        assert spec.shape is not None and spec.dtype is not None
        shape = st.tuples(*[st.just(n) if n is not None else st.integers(0, 6) for n in spec.shape])
        dt = np.dtype(spec.dtype)
        if dt.kind == "f":
            lo = -1e6 if spec.lo is None else spec.lo
            hi = 1e6 if spec.hi is None else spec.hi
            elems = st.floats(lo, hi, allow_nan=False, allow_infinity=False, width=dt.itemsize * 8)
            if spec.allow_inf:
                elems = st.one_of(elems, st.just(math.inf))
            if spec.allow_nan:
                elems = st.one_of(elems, st.just(math.nan))
        elif dt.kind == "b":
            elems = st.booleans()
        else:
            elems = st.integers(int(spec.lo or 0), int(spec.hi if spec.hi is not None else 255))
        s = hnp.arrays(dt, shape, elements=elems)
    return st.one_of(st.none(), s) if spec.optional else s


def message_strategy(cls: type) -> st.SearchStrategy:
    fields = {f.name: strategy_for(f.metadata["spec"]) for f in dataclasses.fields(cls)}

    @st.composite
    def build(draw: st.DrawFn) -> object:
        kw = {k: draw(v) for k, v in fields.items()}
        try:
            return cls(**kw)
        except DecodeError:  # cross-field rules (e.g. range_max > range_min)
            from hypothesis import assume

            assume(False)

    return build()


@pytest.mark.parametrize("tag,cls", TYPES, ids=[t for t, _ in TYPES])
def test_round_trip(tag: str, cls: type) -> None:
    @settings(
        max_examples=60,
        deadline=None,
        suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow],
    )
    @given(message_strategy(cls))
    def check(msg: object) -> None:
        assert decode(encode(msg), cls) == msg  # type: ignore[arg-type]

    check()


@pytest.mark.parametrize("tag,cls", TYPES, ids=[t for t, _ in TYPES])
@settings(max_examples=150, deadline=None)
@given(data=st.binary(max_size=300))
def test_random_bytes_raise_decode_error(tag: str, cls: type, data: bytes) -> None:
    with contextlib.suppress(DecodeError):  # the only acceptable failure
        decode(data, cls)


def _mutate(d: dict, draw: st.DrawFn) -> dict:
    key = draw(st.sampled_from(sorted(d)))
    choice = draw(st.integers(0, 5))
    d = dict(d)
    if choice == 0:
        del d[key]
    elif choice == 1:
        d[key] = draw(
            st.one_of(
                st.none(),
                st.text(max_size=5),
                st.integers(-(2**63), 2**64 - 1),
                st.floats(),
                st.binary(max_size=8),
                st.lists(st.integers(-(2**63), 2**63 - 1), max_size=3),
            )
        )
    elif choice == 2:
        d["extra_" + key] = 1
    elif choice == 3 and isinstance(d[key], dict) and "data" in d[key]:
        arr = dict(d[key])
        arr["data"] = arr["data"][: max(0, len(arr["data"]) - draw(st.integers(1, 8)))]
        d[key] = arr
    elif choice == 4 and isinstance(d[key], dict) and "shape" in d[key]:
        arr = dict(d[key])
        arr["shape"] = draw(st.lists(st.integers(-3, 10**12), max_size=4))
        d[key] = arr
    else:
        d[key] = draw(
            st.sampled_from([float("nan"), float("inf"), -1e300, 1e300, -(2**63), 2**64 - 1, True])
        )
    return d


@pytest.mark.parametrize("tag,cls", TYPES, ids=[t for t, _ in TYPES])
def test_mutated_payloads_raise_decode_error(tag: str, cls: type) -> None:
    @settings(
        max_examples=80,
        deadline=None,
        suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow],
    )
    @given(message_strategy(cls), st.data())
    def check(msg: object, data: st.DataObject) -> None:
        d = msgpack.unpackb(encode(msg), raw=False)  # type: ignore[arg-type]
        bad = msgpack.packb(_mutate(d, data.draw), use_bin_type=True)
        try:
            out = decode(bad, cls)
        except DecodeError:
            return
        # a mutation may leave a valid message (e.g. a number replaced by an allowed one)
        assert isinstance(out, cls)

    check()


def _scan(**kw: object) -> Scan:
    base = dict(
        ranges=np.full(8, 2.0, np.float32),
        angle_min=-math.pi,
        angle_increment=2 * math.pi / 8,
        range_min=0.3,
        range_max=6.0,
        stamp=0.0,
        seq=0,
    )
    base.update(kw)
    return Scan(**base)  # type: ignore[arg-type]


def test_scan_keeps_inf_and_nan_but_refuses_negative_ranges() -> None:
    r = np.array([1.0, np.inf, np.nan, 2.0], np.float32)
    out = decode(encode(_scan(ranges=r)), Scan)
    assert np.isinf(out.ranges[1]) and np.isnan(out.ranges[2])
    with pytest.raises(DecodeError) as e:
        _scan(ranges=np.array([1.0, -0.5], np.float32))
    assert e.value.field == "ranges"


def test_decode_error_names_the_field() -> None:
    d = msgpack.unpackb(encode(Odom(x=1, y=2, yaw=0.5, v=0, w=0, stamp=1, seq=3)), raw=False)
    d["yaw"] = 4.0
    with pytest.raises(DecodeError) as e:
        decode(msgpack.packb(d), Odom)
    assert e.value.field == "yaw" and "maximum" in str(e.value)
    d["yaw"] = float("nan")
    with pytest.raises(DecodeError, match="yaw"):
        decode(msgpack.packb(d), Odom)


def test_wrong_type_tag_and_schema_version() -> None:
    payload = encode(Odom(x=1, y=2, yaw=0.5, v=0, w=0, stamp=1, seq=3))
    with pytest.raises(DecodeError, match="type tag"):
        decode(payload, Scan)
    d = msgpack.unpackb(payload, raw=False)
    d["_v"] = 999
    with pytest.raises(DecodeError, match="schema version"):
        decode(msgpack.packb(d), Odom)


def test_arrays_travel_little_endian_with_dtype_and_shape() -> None:
    s = _scan()
    d = msgpack.unpackb(encode(s), raw=False)
    assert d["ranges"]["dtype"] == "<f4" and d["ranges"]["shape"] == [8]
    assert len(d["ranges"]["data"]) == 32

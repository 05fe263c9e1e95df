"""Versioned binary wire messages for large data (docs/wire-format.md is the specification).

Layout, all little-endian:
    header  magic b"DGRP" | version u16 | type u16 | seq u64 | stamp_ns i64 | frame_id (u16 n + n bytes utf-8)
    arrays  count u8, then per array: dtype u8 | ndim u8 | shape u32 x ndim | raw bytes (C order)
Decoding checks every size, dtype and shape it can, and that float arrays are finite.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from enum import IntEnum
from typing import ClassVar

import numpy as np

from dyngrasp.exceptions import MessageError
from dyngrasp.perception.object_row import OBJECT_DIM

MAGIC = b"DGRP"
VERSION = 3   # 2: Grasps carries objects; 3: with their extent and cut ends
_HEADER = struct.Struct("<4sHHQq")
_DTYPES = {1: np.dtype("<f4"), 2: np.dtype("<f8"), 3: np.dtype("u1"), 4: np.dtype("<u2"),
           5: np.dtype("<i8")}
_CODES = {v: k for k, v in _DTYPES.items()}


class MessageType(IntEnum):
    RGBD = 1
    GRASPS = 2
    ROBOT_STATE = 3
    JOINT_COMMAND = 4


@dataclass(frozen=True)
class Header:
    type: MessageType
    seq: int
    stamp_ns: int
    frame_id: str


@dataclass(frozen=True)
class _Body:
    """A message body: named arrays with fixed dtypes and shapes (-1: any length)."""

    TYPE: ClassVar[MessageType]
    FIELDS: ClassVar[tuple[tuple[str, str, tuple[int, ...]], ...]]

    @classmethod
    def encoding(cls) -> str:
        return f"application/octet-stream;dyngrasp.{cls.__name__}/v{VERSION}"


@dataclass(frozen=True)
class RgbdFrame(_Body):
    """A wrist-camera frame: rgb (H, W, 3) u8, depth (H, W) f32 metres (0 = no return),
    K (3, 3) f64 intrinsics, base_T_cam (4, 4) f64 camera pose at capture."""

    rgb: np.ndarray
    depth: np.ndarray
    K: np.ndarray
    base_T_cam: np.ndarray
    TYPE: ClassVar[MessageType] = MessageType.RGBD
    FIELDS = (("rgb", "u1", (-1, -1, 3)), ("depth", "<f4", (-1, -1)), ("K", "<f8", (3, 3)),
              ("base_T_cam", "<f8", (4, 4)))


@dataclass(frozen=True)
class Grasps(_Body):
    """Grasps (N, 17) f64 in graspnetAPI's layout, camera frame of the source frame; features
    (N, C) f32; base_T_cam (4, 4) f64 of the source frame; timing [compute_ms] f64; objects
    (N, 10) f64, per grasp its object's centre, unit long axis (camera frame; zeros: not
    elongated), extent back and forward along the axis and cut flags of those two ends
    (`dyngrasp.perception.object_row`), or (0, 10) when the perception measures no objects."""

    grasps: np.ndarray
    features: np.ndarray
    base_T_cam: np.ndarray
    timing: np.ndarray
    objects: np.ndarray
    TYPE: ClassVar[MessageType] = MessageType.GRASPS
    FIELDS = (("grasps", "<f8", (-1, 17)), ("features", "<f4", (-1, -1)),
              ("base_T_cam", "<f8", (4, 4)), ("timing", "<f8", (1,)), ("objects", "<f8", (-1, OBJECT_DIM)))

    @property
    def objects_or_none(self) -> np.ndarray | None:
        """objects, or None where the sender measured none."""
        return self.objects if len(self.objects) == len(self.grasps) and len(self.grasps) else None


@dataclass(frozen=True)
class RobotState(_Body):
    """Measured joints q, qd (7,) f64 (rad, rad/s) and gripper [width_m] (1,) f64."""

    q: np.ndarray
    qd: np.ndarray
    gripper: np.ndarray
    TYPE: ClassVar[MessageType] = MessageType.ROBOT_STATE
    FIELDS = (("q", "<f8", (7,)), ("qd", "<f8", (7,)), ("gripper", "<f8", (1,)))


@dataclass(frozen=True)
class JointCommand(_Body):
    """Commanded q, qd, qdd (7,) f64 for the next servo period, and gripper [width_m] (1,) f64."""

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    gripper: np.ndarray
    TYPE: ClassVar[MessageType] = MessageType.JOINT_COMMAND
    FIELDS = (("q", "<f8", (7,)), ("qd", "<f8", (7,)), ("qdd", "<f8", (7,)), ("gripper", "<f8", (1,)))


BODIES: dict[MessageType, type[_Body]] = {b.TYPE: b for b in (RgbdFrame, Grasps, RobotState, JointCommand)}
_TYPE_CODES = frozenset(int(t) for t in BODIES)
# The fields' wire dtypes, built once (np.dtype() per array per message is measurable at 500 Hz).
_WIRE_DTYPES = {d: np.dtype(d) for b in BODIES.values() for _, d, _ in b.FIELDS}


def _check(cls: type[_Body], name: str, arr: np.ndarray, dtype: str, shape: tuple[int, ...]) -> None:
    if arr.dtype != _WIRE_DTYPES[dtype]:
        raise MessageError(f"{cls.__name__}.{name}: dtype {arr.dtype}, expected {np.dtype(dtype)}")
    if arr.ndim != len(shape) or any(s not in (-1, n) for s, n in zip(shape, arr.shape)):
        raise MessageError(f"{cls.__name__}.{name}: shape {arr.shape}, expected {shape} (-1: any)")
    if arr.dtype.kind == "f" and not np.isfinite(arr).all():
        raise MessageError(f"{cls.__name__}.{name}: contains NaN or inf")


class _FixedLayout:
    """The bytes after the frame id of a type whose arrays all have fixed shapes (robot state,
    joint command): the same every time but for the array data, so encoding and decoding work
    from offsets computed once instead of parsing each array's header (what a 500 Hz loop
    wants). Anything that does not fit goes through the general path and its error messages."""

    def __init__(self, cls: type[_Body]):
        self.fields = []   # (name, wire dtype, shape, element count, offset after the frame id)
        parts, off = [struct.pack("<B", len(cls.FIELDS))], 1
        for name, dtype, shape in cls.FIELDS:
            dt = _WIRE_DTYPES[dtype]
            parts.append(struct.pack(f"<BB{len(shape)}I", _CODES[dt], len(shape), *shape))
            off += 2 + 4 * len(shape)
            self.fields.append((name, dt, shape, math.prod(shape), off))
            off += math.prod(shape) * dt.itemsize
        self.array_headers = parts   # to interleave with the data when encoding
        self.size = off
        self._skeleton = [(o - 2 - 4 * len(shape), part)
                          for (_, _, shape, _, o), part in zip(self.fields, parts[1:])]

    def encode(self, body: _Body, head: list[bytes]) -> bytes | None:
        """The message's bytes, or None when an array is off (the general path says why)."""
        parts = head + self.array_headers[:1]
        for (name, dt, shape, _, _), arr_header in zip(self.fields, self.array_headers[1:]):
            arr = getattr(body, name)
            if not (isinstance(arr, np.ndarray) and arr.dtype == dt and arr.shape == shape
                    and np.isfinite(arr).all()):
                return None
            parts.append(arr_header)
            parts.append(arr.tobytes())
        return b"".join(parts)

    def decode(self, cls: type[_Body], data: bytes, start: int) -> _Body | None:
        """The body from data[start:], or None when it is not laid out as expected."""
        if len(data) - start != self.size or data[start] != len(self.fields):
            return None
        for off, arr_header in self._skeleton:
            if data[start + off:start + off + len(arr_header)] != arr_header:
                return None
        arrays = {}
        for name, dt, shape, count, off in self.fields:
            arr = np.frombuffer(data, dt, count, start + off).reshape(shape)
            if not np.isfinite(arr).all():
                return None
            arrays[name] = arr.copy()
        return cls(**arrays)


_FIXED = {b: _FixedLayout(b) for b in BODIES.values() if all(-1 not in sh for _, _, sh in b.FIELDS)}


def encode(body: _Body, seq: int, stamp_ns: int, frame_id: str = "") -> bytes:
    """Bytes of one message; the arrays are validated and cast to their wire dtypes."""
    fid = frame_id.encode("utf-8")
    if len(fid) > 0xFFFF:
        raise MessageError("frame_id longer than 65535 bytes")
    head = [_HEADER.pack(MAGIC, VERSION, int(body.TYPE), seq, stamp_ns), struct.pack("<H", len(fid)), fid]
    fixed = _FIXED.get(type(body))
    if fixed is not None:
        data = fixed.encode(body, head)
        if data is not None:
            return data
    parts = head + [struct.pack("<B", len(body.FIELDS))]
    for name, dtype, shape in body.FIELDS:
        arr = np.ascontiguousarray(getattr(body, name), dtype=_WIRE_DTYPES[dtype])
        _check(type(body), name, arr, dtype, shape)
        parts.append(struct.pack(f"<BB{arr.ndim}I", _CODES[arr.dtype], arr.ndim, *arr.shape))
        parts.append(arr.tobytes())
    return b"".join(parts)


def decode(data: bytes) -> tuple[Header, _Body]:
    """(header, body) of a message; MessageError names what is wrong with a bad one."""
    view = memoryview(data)
    if len(view) < _HEADER.size + 3:
        raise MessageError(f"truncated: {len(view)} bytes is shorter than a header")
    magic, version, mtype, seq, stamp_ns = _HEADER.unpack_from(view, 0)
    if magic != MAGIC:
        raise MessageError(f"not a dyngrasp message (magic {bytes(magic)!r})")
    if version != VERSION:
        raise MessageError(f"wire version {version}, this build reads {VERSION}")
    if mtype not in _TYPE_CODES:
        raise MessageError(f"unknown message type {mtype}")
    cls = BODIES[MessageType(mtype)]
    off = _HEADER.size
    (n_fid,) = struct.unpack_from("<H", view, off)
    off += 2
    if off + n_fid + 1 > len(view):
        raise MessageError("truncated in frame_id")
    try:
        frame_id = bytes(view[off:off + n_fid]).decode("utf-8")
    except UnicodeDecodeError as err:
        raise MessageError(f"frame_id is not utf-8: {err}") from None
    off += n_fid
    fixed = _FIXED.get(cls)
    if fixed is not None:
        body = fixed.decode(cls, data, off)
        if body is not None:
            return Header(MessageType(mtype), seq, stamp_ns, frame_id), body
    (count,) = struct.unpack_from("<B", view, off)
    off += 1
    if count != len(cls.FIELDS):
        raise MessageError(f"{cls.__name__}: {count} arrays, expected {len(cls.FIELDS)}")
    arrays = {}
    for name, dtype, shape in cls.FIELDS:
        if off + 2 > len(view):
            raise MessageError(f"truncated before {cls.__name__}.{name}")
        code, ndim = struct.unpack_from("<BB", view, off)
        off += 2
        if code not in _DTYPES or off + 4 * ndim > len(view):
            raise MessageError(f"{cls.__name__}.{name}: bad dtype code {code} or truncated shape")
        dims = struct.unpack_from(f"<{ndim}I", view, off)
        off += 4 * ndim
        dt = _DTYPES[code]
        nbytes = math.prod(dims) * dt.itemsize
        if off + nbytes > len(view):
            raise MessageError(f"truncated in {cls.__name__}.{name}: needs {nbytes} bytes, "
                               f"{len(view) - off} left")
        arr = np.frombuffer(view[off:off + nbytes], dtype=dt).reshape(dims).copy()
        off += nbytes
        _check(cls, name, arr, dtype, shape)
        arrays[name] = arr
    if off != len(view):
        raise MessageError(f"{len(view) - off} trailing bytes after {cls.__name__}")
    return Header(MessageType(mtype), seq, stamp_ns, frame_id), cls(**arrays)


def decoder(cls: type[_Body]):
    """A decode function that accepts only messages of type cls: bytes -> (header, body)."""
    def decode_only(data: bytes) -> tuple[Header, _Body]:
        header, body = decode(data)
        if not isinstance(body, cls):
            raise MessageError(f"expected {cls.__name__}, got {type(body).__name__}")
        return header, body
    return decode_only


def check_header(data: bytes, cls: type[_Body]) -> None:
    """The cheap part of `decode`: size, magic, version and type (for newest-only inboxes)."""
    if len(data) < _HEADER.size + 3:
        raise MessageError(f"truncated: {len(data)} bytes is shorter than a header")
    magic, version, mtype = struct.unpack_from("<4sHH", data, 0)
    if magic != MAGIC:
        raise MessageError(f"not a dyngrasp message (magic {bytes(magic)!r})")
    if version != VERSION:
        raise MessageError(f"wire version {version}, this build reads {VERSION}")
    if mtype != int(cls.TYPE):
        raise MessageError(f"expected {cls.__name__}, got message type {mtype}")

"""The fields the planner needs, read straight from a serialized ``MarkerArray`` (CDR bytes).

rclpy turns a 10,000-marker array into Python objects in about a second; the objects node
subscribes with ``raw=True`` instead and calls :func:`parse_marker_array`, which walks the
bytes once (compiled by numba, or as plain Python under ``NUMBA_DISABLE_JIT``) and returns
numpy arrays, one entry per marker. Every other field is skipped, bounds-checked.

Wire format (ROS 2 Jazzy, XCDR1 plain CDR as rmw_fastrtps writes it): a 4-byte
encapsulation header (``00 01`` = little endian, then 2 option bytes), then the payload.
Primitives are aligned to their size counted from the payload start; a string is a uint32
length (NUL included) and the bytes; a sequence is a uint32 count and the elements (aligned
to their first member only when there is one). ``visualization_msgs/Marker`` in order:
header (int32 sec, uint32 nanosec, string frame_id), string ns, int32 id, type, action,
pose (7 float64), scale (3 float64), color (4 float32), lifetime (int32, uint32), bool
frame_locked, sequence<Point> points, sequence<ColorRGBA> colors, string texture_resource,
CompressedImage texture (stamp, string frame_id, string format, sequence<uint8> data),
sequence<UVCoordinate> (2 float32), string text, string mesh_resource, MeshFile (string
filename, sequence<uint8> data), bool mesh_use_embedded_materials.

Strings follow rclpy: decoded as UTF-8 with replacement characters, cut at the first NUL.
Anything else (big endian, other representations, truncated or inconsistent data) raises
:class:`AdapterError`; :func:`supports_representation` tells a caller beforehand whether
to fall back to rclpy's deserialization.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from typing import Callable

import numpy as np

from msg_adapters.errors import AdapterError

ENCAPSULATION_BYTES = 4  # representation id (2 bytes, big endian) + options (2 bytes)
CDR_LITTLE_ENDIAN = b"\x00\x01"  # the only representation id parsed here (XCDR1 plain CDR)
U32_BYTES = 4  # string lengths, sequence counts, int32/uint32 fields
F64_BYTES = 8  # float64 fields (and their alignment)
TIME_BYTES = 8  # builtin_interfaces/Time and Duration: int32 sec + uint32 nanosec
ENUM_FIELDS_BYTES = 12  # Marker.id, type, action: 3 x int32 (no padding between)
POSE_SCALE_DOUBLES = 10  # Pose (Point 3 + Quaternion 4) and Vector3 scale, contiguous float64
COLOR_LIFETIME_BYTES = 24  # ColorRGBA (4 x float32) + Duration lifetime (int32 + uint32)
BOOL_BYTES = 1
POINT_BYTES = 24  # geometry_msgs/Point: 3 x float64
COLOR_BYTES = 16  # std_msgs/ColorRGBA: 4 x float32
UV_BYTES = 8  # visualization_msgs/UVCoordinate: 2 x float32
MIN_MARKER_BYTES = 186  # every field present, strings of length 0, sequences empty, no padding
MAX_TRAILING_PADDING = 3  # a serializer may pad the payload to a multiple of 4 bytes
NS_PER_S = 1_000_000_000  # [ns/s]

# Kernel status codes: 0 is success; the helpers return the negated code as next offset.
OK = 0
TRUNCATED = 1
STRING_TOO_LONG = 2
COUNT_TOO_LARGE = 3
TRAILING_BYTES = 4
_REASONS = {
    TRUNCATED: "data ends inside a field",
    STRING_TOO_LONG: "a string length exceeds the remaining bytes",
    COUNT_TOO_LARGE: "a sequence count exceeds the remaining bytes",
    TRAILING_BYTES: "unexpected bytes after the last marker",
}

# Rows of the kernel's output tables.
FLOAT_FIELDS = ("x", "y", "z", "qx", "qy", "qz", "qw", "length_m", "width_m", "height_m")
VELOCITY_ROW = len(FLOAT_FIELDS)  # vx, vy, vz follow the pose and scale rows
FLOAT_ROWS = VELOCITY_ROW + 3
INT_FIELDS = ("id", "type", "action")
ENUM_FIELDS = len(INT_FIELDS)  # int32 rows read from the marker
FRAME_RUN_ROW, NS_RUN_ROW = ENUM_FIELDS, ENUM_FIELDS + 1  # per-marker string run ids
INT_ROWS = ENUM_FIELDS + 2


@dataclass(frozen=True)
class MarkerFields:
    """The planner's fields of every marker of one MarkerArray, as read-only numpy arrays."""

    id: np.ndarray  # int32
    type: np.ndarray  # int32
    action: np.ndarray  # int32
    x: np.ndarray  # float64, pose.position
    y: np.ndarray
    z: np.ndarray
    qx: np.ndarray  # float64, pose.orientation
    qy: np.ndarray
    qz: np.ndarray
    qw: np.ndarray
    length_m: np.ndarray  # float64, scale.x
    width_m: np.ndarray  # scale.y
    height_m: np.ndarray  # scale.z
    vx: np.ndarray  # float64, points[0]; NaN without points
    vy: np.ndarray
    vz: np.ndarray
    has_velocity: np.ndarray  # bool, the marker has at least one point
    stamp_ns: np.ndarray  # int64, header.stamp sec * 1e9 + nanosec
    frame_index: np.ndarray  # int32 index into frames
    ns_index: np.ndarray  # int32 index into namespaces
    frames: tuple[str, ...]  # distinct header.frame_id values, in order of appearance
    namespaces: tuple[str, ...]  # distinct ns values, in order of appearance

    def __len__(self) -> int:
        return int(self.id.shape[0])


# --- kernel helpers (plain Python, also compiled by numba) ------------------------------
# Offsets count from the payload start; a negative "next offset" is a negated status code.


def _align(offset: int, size: int) -> int:
    """``offset`` rounded up to a multiple of ``size`` (a power of two)."""
    return (offset + size - 1) & -size


def _read_string(u32v: np.ndarray, offset: int, n: int) -> tuple[int, int]:
    """(first byte, next offset) of the string at ``offset``."""
    offset = _align(offset, U32_BYTES)
    if offset + U32_BYTES > n:
        return 0, -TRUNCATED
    length = np.int64(u32v[offset >> 2])
    start = offset + U32_BYTES
    if length > n - start:
        return 0, -STRING_TOO_LONG
    return start, start + length


def _c_string_length(u8: np.ndarray, start: int, end: int) -> int:
    """Bytes of ``u8[start:end]`` before the first NUL (rclpy cuts strings there)."""
    k = start
    while k < end and u8[k] != 0:
        k += 1
    return k - start


def _same_bytes(u8: np.ndarray, a: int, b: int, length: int) -> bool:
    """Whether ``u8[a:a+length]`` equals ``u8[b:b+length]``."""
    for k in range(length):
        if u8[a + k] != u8[b + k]:
            return False
    return True


def _read_sequence(
    u32v: np.ndarray, offset: int, n: int, elem_bytes: int, elem_align: int
) -> tuple[int, int, int]:
    """(count, first element, next offset) of the sequence at ``offset``."""
    offset = _align(offset, U32_BYTES)
    if offset + U32_BYTES > n:
        return 0, 0, -TRUNCATED
    count = np.int64(u32v[offset >> 2])
    start = offset + U32_BYTES
    if count == 0:
        return 0, start, start
    start = _align(start, elem_align)
    if start > n or count * elem_bytes > n - start:
        return 0, 0, -COUNT_TOO_LARGE
    return count, start, start + count * elem_bytes


def _skip(offset: int, align: int, size: int, n: int) -> int:
    """Next offset after a fixed-size field of ``size`` bytes aligned to ``align``."""
    offset = _align(offset, align)
    if offset + size > n:
        return -TRUNCATED
    return offset + size


def _skip_string(u32v: np.ndarray, offset: int, n: int) -> int:
    """Next offset after the string at ``offset``."""
    return _read_string(u32v, offset, n)[1]


def _skip_sequence(u32v: np.ndarray, offset: int, n: int, elem_bytes: int, elem_align: int) -> int:
    """Next offset after the sequence at ``offset``."""
    return _read_sequence(u32v, offset, n, elem_bytes, elem_align)[2]


def _skip_tail(u32v: np.ndarray, offset: int, n: int) -> int:
    """Next offset after the fields behind ``points`` (colors .. mesh_use_embedded_materials)."""
    offset = _skip_sequence(u32v, offset, n, COLOR_BYTES, U32_BYTES)  # colors
    if offset >= 0:
        offset = _skip_string(u32v, offset, n)  # texture_resource
    if offset >= 0:
        offset = _skip(offset, U32_BYTES, TIME_BYTES, n)  # texture.header.stamp
    if offset >= 0:
        offset = _skip_string(u32v, offset, n)  # texture.header.frame_id
    if offset >= 0:
        offset = _skip_string(u32v, offset, n)  # texture.format
    if offset >= 0:
        offset = _skip_sequence(u32v, offset, n, 1, 1)  # texture.data
    if offset >= 0:
        offset = _skip_sequence(u32v, offset, n, UV_BYTES, U32_BYTES)  # uv_coordinates
    if offset >= 0:
        offset = _skip_string(u32v, offset, n)  # text
    if offset >= 0:
        offset = _skip_string(u32v, offset, n)  # mesh_resource
    if offset >= 0:
        offset = _skip_string(u32v, offset, n)  # mesh_file.filename
    if offset >= 0:
        offset = _skip_sequence(u32v, offset, n, 1, 1)  # mesh_file.data
    if offset >= 0:
        offset = _skip(offset, 1, BOOL_BYTES, n)  # mesh_use_embedded_materials
    return offset


def _intern_run(
    u8: np.ndarray, spans: np.ndarray, runs: int, start: int, length: int
) -> tuple[int, int]:
    """(run id, run count): a new run unless the string equals the previous marker's."""
    if runs > 0 and spans[1, runs - 1] == length:
        if _same_bytes(u8, spans[0, runs - 1], start, length):
            return runs - 1, runs
    spans[0, runs] = start
    spans[1, runs] = length
    return runs, runs + 1


def _parse_payload(
    u8: np.ndarray,
    n: int,
    i32v: np.ndarray,
    u32v: np.ndarray,
    f64v: np.ndarray,
    count: int,
    floats: np.ndarray,
    ints: np.ndarray,
    stamps: np.ndarray,
    has_velocity: np.ndarray,
    frame_spans: np.ndarray,
    ns_spans: np.ndarray,
) -> tuple[int, int, int, int, int]:
    """Fill the output tables; (status, marker, offset, frame runs, ns runs)."""
    offset = U32_BYTES  # after the marker count
    frame_runs = 0
    ns_runs = 0
    for i in range(count):
        at = offset
        offset = _skip(offset, U32_BYTES, TIME_BYTES, n)  # header.stamp
        if offset < 0:
            return -offset, i, at, frame_runs, ns_runs
        stamps[i] = np.int64(i32v[(offset - TIME_BYTES) >> 2]) * NS_PER_S + np.int64(
            u32v[(offset - U32_BYTES) >> 2]
        )
        at = offset
        start, offset = _read_string(u32v, offset, n)  # header.frame_id
        if offset < 0:
            return -offset, i, at, frame_runs, ns_runs
        length = _c_string_length(u8, start, offset)
        ints[FRAME_RUN_ROW, i], frame_runs = _intern_run(
            u8, frame_spans, frame_runs, start, length
        )
        at = offset
        start, offset = _read_string(u32v, offset, n)  # ns
        if offset < 0:
            return -offset, i, at, frame_runs, ns_runs
        length = _c_string_length(u8, start, offset)
        ints[NS_RUN_ROW, i], ns_runs = _intern_run(u8, ns_spans, ns_runs, start, length)
        at = offset
        offset = _skip(offset, U32_BYTES, ENUM_FIELDS_BYTES, n)  # id, type, action
        if offset < 0:
            return -offset, i, at, frame_runs, ns_runs
        first = (offset - ENUM_FIELDS_BYTES) >> 2
        for k in range(ENUM_FIELDS):
            ints[k, i] = i32v[first + k]
        at = offset
        offset = _skip(offset, F64_BYTES, POSE_SCALE_DOUBLES * F64_BYTES, n)  # pose, scale
        if offset < 0:
            return -offset, i, at, frame_runs, ns_runs
        first = (offset >> 3) - POSE_SCALE_DOUBLES
        for k in range(POSE_SCALE_DOUBLES):
            floats[k, i] = f64v[first + k]
        at = offset
        offset = _skip(offset, U32_BYTES, COLOR_LIFETIME_BYTES, n)  # color, lifetime
        if offset >= 0:
            offset = _skip(offset, 1, BOOL_BYTES, n)  # frame_locked
        if offset < 0:
            return -offset, i, at, frame_runs, ns_runs
        at = offset
        points, start, offset = _read_sequence(u32v, offset, n, POINT_BYTES, F64_BYTES)
        if offset < 0:
            return -offset, i, at, frame_runs, ns_runs
        has_velocity[i] = points > 0
        for k in range(3):
            floats[VELOCITY_ROW + k, i] = f64v[(start >> 3) + k] if points > 0 else np.nan
        at = offset
        offset = _skip_tail(u32v, offset, n)
        if offset < 0:
            return -offset, i, at, frame_runs, ns_runs
    if n - offset > MAX_TRAILING_PADDING:
        return TRAILING_BYTES, count, offset, frame_runs, ns_runs
    return OK, count, offset, frame_runs, ns_runs


_HELPERS = (
    _align,
    _read_string,
    _c_string_length,
    _same_bytes,
    _read_sequence,
    _skip,
    _skip_string,
    _skip_sequence,
    _skip_tail,
    _intern_run,
)

_kernel: Callable | None = None
_backend = ""


def _build_kernel() -> tuple[Callable, str]:
    """The numba-compiled kernel, or the plain function without numba or under DISABLE_JIT."""
    try:
        import numba
        from numba.extending import register_jitable
    except ImportError:
        return _parse_payload, "python"
    if numba.config.DISABLE_JIT:
        return _parse_payload, "python"
    for helper in _HELPERS:
        register_jitable(helper)
    return numba.njit(cache=True, nogil=True)(_parse_payload), "numba"


def _get_kernel() -> Callable:
    global _kernel, _backend
    if _kernel is None:
        _kernel, _backend = _build_kernel()
    return _kernel


# --- public API -------------------------------------------------------------------------


def supports_representation(data: bytes | bytearray | memoryview) -> bool:
    """Whether :func:`parse_marker_array` reads this encapsulation (little-endian plain CDR)."""
    head = bytes(memoryview(data)[:2])
    return head == CDR_LITTLE_ENDIAN and sys.byteorder == "little"


def first_stamp_ns(data: bytes | bytearray | memoryview) -> int | None:
    """The header stamp [ns] of the first marker, read without parsing the array; None when
    there is no marker or the bytes are not a representation this module reads."""
    view = memoryview(data)
    start = ENCAPSULATION_BYTES + U32_BYTES  # the first marker starts after the count
    if not supports_representation(view) or len(view) < start + TIME_BYTES:
        return None
    count, sec, nanosec = np.frombuffer(view[ENCAPSULATION_BYTES : start + TIME_BYTES], "<u4")
    return int(np.int32(sec)) * NS_PER_S + int(nanosec) if count else None


def warm_up_marker_parser() -> str:
    """Compile the parser now (at node start, not on the first message); its backend name."""
    empty = CDR_LITTLE_ENDIAN + bytes(ENCAPSULATION_BYTES - len(CDR_LITTLE_ENDIAN) + U32_BYTES)
    parse_marker_array(empty)
    return _backend


def parse_marker_array(data: bytes | bytearray | memoryview) -> MarkerFields:
    """The planner's fields of a serialized ``visualization_msgs/MarkerArray``.

    Raises :class:`AdapterError` for unsupported representations and malformed data.
    """
    raw = np.frombuffer(data, dtype=np.uint8)
    if raw.shape[0] < ENCAPSULATION_BYTES + U32_BYTES:
        raise AdapterError(f"MarkerArray CDR: {raw.shape[0]} bytes, too short for a message")
    if not supports_representation(data):
        rep = bytes(raw[:2]).hex()
        raise AdapterError(
            f"MarkerArray CDR: representation 0x{rep} is not little-endian plain CDR (0x0001)"
        )
    u8, n = _aligned_payload(raw)
    count = int(u8.view(np.uint32)[0])
    if count * MIN_MARKER_BYTES > n - U32_BYTES:
        raise AdapterError(
            f"MarkerArray CDR: {count} markers cannot fit in {n - U32_BYTES} payload bytes"
        )
    return _parse(u8, n, count)


def _aligned_payload(raw: np.ndarray) -> tuple[np.ndarray, int]:
    """The payload copied to an 8-byte aligned buffer padded to whole words; its length."""
    n = raw.shape[0] - ENCAPSULATION_BYTES
    words = np.zeros(n // F64_BYTES + 1, dtype=np.float64)
    u8 = words.view(np.uint8)
    u8[:n] = raw[ENCAPSULATION_BYTES:]
    return u8, n


def _parse(u8: np.ndarray, n: int, count: int) -> MarkerFields:
    floats = np.empty((FLOAT_ROWS, count), dtype=np.float64)
    ints = np.empty((INT_ROWS, count), dtype=np.int32)
    stamps = np.empty(count, dtype=np.int64)
    has_velocity = np.empty(count, dtype=np.bool_)
    frame_spans = np.empty((2, count), dtype=np.int64)
    ns_spans = np.empty((2, count), dtype=np.int64)
    status, marker, offset, frame_runs, ns_runs = _get_kernel()(
        u8,
        n,
        u8.view(np.int32),
        u8.view(np.uint32),
        u8.view(np.float64),
        count,
        floats,
        ints,
        stamps,
        has_velocity,
        frame_spans,
        ns_spans,
    )
    if status != OK:
        raise AdapterError(
            f"MarkerArray CDR: {_REASONS[status]} (marker {marker} of {count}, "
            f"byte {offset + ENCAPSULATION_BYTES} of {n + ENCAPSULATION_BYTES})"
        )
    frames, frame_of_run = _intern(u8, frame_spans, frame_runs)
    namespaces, ns_of_run = _intern(u8, ns_spans, ns_runs)
    columns = {name: floats[k] for k, name in enumerate(FLOAT_FIELDS)}
    columns.update({f"v{axis}": floats[VELOCITY_ROW + k] for k, axis in enumerate("xyz")})
    columns.update({name: ints[k] for k, name in enumerate(INT_FIELDS)})
    columns.update(
        has_velocity=has_velocity,
        stamp_ns=stamps,
        frame_index=frame_of_run[ints[FRAME_RUN_ROW]],
        ns_index=ns_of_run[ints[NS_RUN_ROW]],
    )
    for array in columns.values():
        array.flags.writeable = False
    return MarkerFields(frames=frames, namespaces=namespaces, **columns)


def _intern(u8: np.ndarray, spans: np.ndarray, runs: int) -> tuple[tuple[str, ...], np.ndarray]:
    """The distinct strings of the runs and each run's index into them."""
    index: dict[str, int] = {}
    of_run = np.empty(runs, dtype=np.int32)
    for r in range(runs):
        start, length = int(spans[0, r]), int(spans[1, r])
        text = u8[start : start + length].tobytes().decode("utf-8", errors="replace")
        of_run[r] = index.setdefault(text, len(index))
    return tuple(index), of_run

"""msg_adapters.marker_cdr: every parsed field equals rclpy's deserialization of the same bytes.

Messages are built with rclpy's classes and serialized by rclpy (rmw_fastrtps), so the layout
under test is the real one. Both kernels run: the numba-compiled one and the plain Python
one (what ``NUMBA_DISABLE_JIT`` selects). ``python test/msg_adapters/test_marker_cdr.py``
prints parse times against rclpy.
"""

from __future__ import annotations

import math
import struct
import sys
import time
from typing import Iterator, Sequence

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import CompressedImage
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray, MeshFile, UVCoordinate

from cormcts_ros.planner import Agent, StraightRoadFrame
from msg_adapters import AdapterError, encode_objects, time_from_ns
from msg_adapters import marker_cdr as mc

FRAME = StraightRoadFrame(origin_x_m=100.0, origin_y_m=-20.0, heading_rad=0.7, frame_id="map")
STAMP = time_from_ns(1_234_567_890_123)
FLOAT_ATTRS = {  # MarkerFields name -> path in the Marker message
    "x": ("pose", "position", "x"),
    "y": ("pose", "position", "y"),
    "z": ("pose", "position", "z"),
    "qx": ("pose", "orientation", "x"),
    "qy": ("pose", "orientation", "y"),
    "qz": ("pose", "orientation", "z"),
    "qw": ("pose", "orientation", "w"),
    "length_m": ("scale", "x"),
    "width_m": ("scale", "y"),
    "height_m": ("scale", "z"),
}


@pytest.fixture(params=["numba", "python"])
def kernel(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> Iterator[str]:
    """Run the test with the compiled kernel and again with the plain Python one."""
    if request.param == "numba":
        if mc.warm_up_marker_parser() != "numba":
            pytest.skip("numba is disabled (NUMBA_DISABLE_JIT) or not installed")
    else:
        monkeypatch.setattr(mc, "_kernel", mc._parse_payload)
    yield request.param


# --- helpers ----------------------------------------------------------------------------


def _attr(obj: object, path: Sequence[str]) -> object:
    for name in path:
        obj = getattr(obj, name)
    return obj


def _bits(values: Sequence[float]) -> np.ndarray:
    """Float64 values as their bit patterns, so NaN == NaN and -0.0 != 0.0."""
    return np.asarray(values, dtype=np.float64).view(np.uint64)


def _serialize(markers: Sequence[Marker]) -> bytes:
    return serialize_message(MarkerArray(markers=list(markers)))


def assert_matches_rclpy(data: bytes) -> mc.MarkerFields:
    """Parse ``data`` and compare every field with rclpy's deserialization of it."""
    fields = mc.parse_marker_array(data)
    markers = deserialize_message(data, MarkerArray).markers
    assert len(fields) == len(markers)
    for name in ("id", "type", "action"):
        assert getattr(fields, name).dtype == np.int32
        assert getattr(fields, name).tolist() == [getattr(m, name) for m in markers], name
    for name, path in FLOAT_ATTRS.items():
        want = _bits([_attr(m, path) for m in markers])
        np.testing.assert_array_equal(_bits(getattr(fields, name)), want, err_msg=name)
    for axis in "xyz":
        want = [getattr(m.points[0], axis) if m.points else math.nan for m in markers]
        np.testing.assert_array_equal(_bits(getattr(fields, f"v{axis}")), _bits(want))
    assert fields.has_velocity.dtype == np.bool_
    assert fields.has_velocity.tolist() == [len(m.points) > 0 for m in markers]
    assert fields.stamp_ns.dtype == np.int64
    assert fields.stamp_ns.tolist() == [
        m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec for m in markers
    ]
    _assert_strings(fields.frames, fields.frame_index, [m.header.frame_id for m in markers])
    _assert_strings(fields.namespaces, fields.ns_index, [m.ns for m in markers])
    return fields


def _assert_strings(table: tuple[str, ...], index: np.ndarray, want: list[str]) -> None:
    """``table`` holds the distinct strings in order of appearance; ``index`` points into it."""
    assert index.dtype == np.int32
    assert table == tuple(dict.fromkeys(want))
    assert [table[k] for k in index.tolist()] == want


def _marker(
    frame_id: str = "map",
    ns: str = "objects",
    marker_id: int = 1,
    points: int = 1,
    text: str = "",
    extras: bool = False,
) -> Marker:
    """A marker with distinct values everywhere; ``extras`` fills every skipped field too."""
    m = Marker(ns=ns, id=marker_id, type=Marker.CUBE, action=Marker.ADD, text=text)
    m.header.frame_id = frame_id
    m.header.stamp = Time(sec=-7 + marker_id, nanosec=999_999_999 - marker_id)
    m.pose.position = Point(x=1.5 + marker_id, y=-2.25, z=0.125)
    m.pose.orientation.x, m.pose.orientation.y = 0.1, -0.2
    m.pose.orientation.z, m.pose.orientation.w = 0.3, 0.9
    m.scale.x, m.scale.y, m.scale.z = 4.5, 1.8, 1.5
    m.points = [Point(x=10.0 * k + 1.0, y=-3.0 - k, z=0.5 * k) for k in range(points)]
    if extras:
        m.color = ColorRGBA(r=0.1, g=0.2, b=0.3, a=0.4)
        m.lifetime.sec, m.lifetime.nanosec = 3, 500
        m.frame_locked = True
        m.colors = [ColorRGBA(r=float(k)) for k in range(points + 2)]
        m.texture_resource = "embedded://tex"
        m.texture = CompressedImage(format="png", data=bytes(range(7)))
        m.texture.header.frame_id = "cam"
        m.uv_coordinates = [UVCoordinate(u=0.5, v=0.25) for _ in range(3)]
        m.mesh_resource = "embedded://mesh.stl"
        m.mesh_file = MeshFile(filename="mesh.stl", data=b"solid x\n" * 5)
        m.mesh_use_embedded_materials = True
    return m


# --- layout -------------------------------------------------------------------------------


def test_layout_summary_matches_the_installed_definition() -> None:
    """The field order this parser walks is the installed Jazzy Marker definition."""
    assert list(Marker.get_fields_and_field_types().items()) == [
        ("header", "std_msgs/Header"),
        ("ns", "string"),
        ("id", "int32"),
        ("type", "int32"),
        ("action", "int32"),
        ("pose", "geometry_msgs/Pose"),
        ("scale", "geometry_msgs/Vector3"),
        ("color", "std_msgs/ColorRGBA"),
        ("lifetime", "builtin_interfaces/Duration"),
        ("frame_locked", "boolean"),
        ("points", "sequence<geometry_msgs/Point>"),
        ("colors", "sequence<std_msgs/ColorRGBA>"),
        ("texture_resource", "string"),
        ("texture", "sensor_msgs/CompressedImage"),
        ("uv_coordinates", "sequence<visualization_msgs/UVCoordinate>"),
        ("text", "string"),
        ("mesh_resource", "string"),
        ("mesh_file", "visualization_msgs/MeshFile"),
        ("mesh_use_embedded_materials", "boolean"),
    ]
    assert list(CompressedImage.get_fields_and_field_types().values()) == [
        "std_msgs/Header",
        "string",
        "sequence<uint8>",
    ]
    assert list(MeshFile.get_fields_and_field_types().values()) == ["string", "sequence<uint8>"]
    assert list(UVCoordinate.get_fields_and_field_types().values()) == ["float", "float"]


def test_minimum_marker_size_is_a_lower_bound() -> None:
    """The marker-count check never rejects a real message (rclpy writes empty strings as 1)."""
    one, two = _serialize([Marker()]), _serialize([Marker(), Marker()])
    assert len(two) - len(one) >= mc.MIN_MARKER_BYTES


# --- content --------------------------------------------------------------------------------


def test_encoded_objects_match(kernel: str) -> None:
    agents = [Agent(k * 3, 10.0 * k, 0.5 * k - 2.0, 3.0 + k, 4.0 + 0.1 * k, 1.9) for k in range(9)]
    data = serialize_message(encode_objects(agents, FRAME, STAMP))
    fields = assert_matches_rclpy(data)
    assert fields.frames == ("map",) and fields.namespaces == ("objects",)
    assert fields.action.tolist() == [Marker.DELETEALL] + [Marker.ADD] * 9
    assert fields.id[1:].tolist() == [a.agent_id for a in agents]
    assert not fields.has_velocity[0] and fields.has_velocity[1:].all()


def test_every_skipped_field_filled_and_several_frames_and_namespaces(kernel: str) -> None:
    markers = [
        _marker("map", "objects", 1, points=1, extras=True),
        _marker("map", "labels", 2, points=0, text="truck №7 🚚", extras=True),
        _marker("odom", "objects", 3, points=4, extras=True),
        _marker("map", "objects", 4, points=0),
        _marker("mäp/ü", "labels", 5, points=2, text="x" * 13, extras=True),
        _marker("odom", "objects", 6, points=1, extras=True),
    ]
    fields = assert_matches_rclpy(_serialize(markers))
    assert fields.frames == ("map", "odom", "mäp/ü")
    assert fields.namespaces == ("objects", "labels")
    assert fields.frame_index.tolist() == [0, 0, 1, 0, 2, 1]
    assert fields.vx[2] == 1.0 and math.isnan(fields.vx[1])


@pytest.mark.parametrize("length", range(9))
@pytest.mark.parametrize(
    "field", ["frame_id", "ns", "text", "texture_resource", "mesh_resource", "format", "filename"]
)
def test_odd_string_lengths_keep_alignment(kernel: str, field: str, length: int) -> None:
    """Every string length mod 8 before the float64 fields and the next marker."""
    value = "abcdefghi"[:length]
    markers = []
    for k in range(3):
        m = _marker(marker_id=k + 1, points=k % 2 + 1, extras=True)
        owner = {"frame_id": m.header, "format": m.texture, "filename": m.mesh_file}.get(field, m)
        setattr(owner, field, value)
        markers.append(m)
    assert_matches_rclpy(_serialize(markers))


@pytest.mark.parametrize("data_len", [0, 1, 2, 3, 5, 9])
def test_byte_sequences_and_uv_of_any_length(kernel: str, data_len: int) -> None:
    m = _marker(extras=True, points=2)
    m.texture.data = bytes(range(data_len))
    m.mesh_file.data = bytes(data_len + 1)
    m.uv_coordinates = [UVCoordinate(u=0.1 * k) for k in range(data_len)]
    m.colors = [ColorRGBA(g=0.5)] * data_len
    assert_matches_rclpy(_serialize([m, _marker(marker_id=2), m]))


def test_empty_marker_array(kernel: str) -> None:
    fields = assert_matches_rclpy(serialize_message(MarkerArray()))
    assert len(fields) == 0 and fields.frames == () and fields.namespaces == ()
    assert fields.x.shape == (0,) and fields.frame_index.shape == (0,)


def test_default_markers_and_extreme_values(kernel: str) -> None:
    extreme = _marker(marker_id=-(2**31), points=1)
    extreme.type, extreme.action = 2**31 - 1, -5
    extreme.header.stamp = Time(sec=-(2**31), nanosec=2**32 - 1)
    extreme.pose.position = Point(x=math.nan, y=math.inf, z=-0.0)
    extreme.points = [Point(x=-math.inf, y=5e-324, z=1.7976931348623157e308)]
    fields = assert_matches_rclpy(_serialize([Marker(), extreme, Marker()]))
    assert fields.stamp_ns[1] == -(2**31) * 1_000_000_000 + 2**32 - 1
    assert fields.frames == ("", "map") and fields.namespaces == ("", "objects")


def test_ten_thousand_objects(kernel: str) -> None:
    agents = [Agent(k, 0.5 * k, (k % 7) - 3.0, 0.01 * k, 4.5, 1.8) for k in range(10_000)]
    fields = assert_matches_rclpy(serialize_message(encode_objects(agents, FRAME, STAMP)))
    assert len(fields) == 10_001 and fields.id[-1] == 9_999


def test_arrays_are_read_only() -> None:
    fields = mc.parse_marker_array(_serialize([_marker()]))
    with pytest.raises(ValueError):
        fields.x[0] = 0.0


# --- strings as rclpy reads them --------------------------------------------------------


def _patched(data: bytes, old: bytes, new: bytes) -> bytes:
    assert data.count(old) == 1
    return data.replace(old, new)


def test_invalid_utf8_is_replaced_like_rclpy(kernel: str) -> None:
    data = _patched(_serialize([_marker(frame_id="mapA")]), b"mapA", b"ma\xffA")
    fields = assert_matches_rclpy(data)
    assert fields.frames == ("ma\ufffdA",)


def test_embedded_nul_and_missing_terminator_like_rclpy(kernel: str) -> None:
    data = _patched(_serialize([_marker(frame_id="mapA", ns="objZ")]), b"mapA", b"m\x00pA")
    data = _patched(data, b"objZ\x00", b"objZY")  # no NUL: rclpy keeps every byte
    fields = assert_matches_rclpy(data)
    assert fields.frames == ("m",) and fields.namespaces == ("objZY",)


# --- random markers -----------------------------------------------------------------------

text_st = st.text(
    st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"), max_size=9
)
float_st = st.floats(allow_nan=True, allow_infinity=True)
int32_st = st.integers(-(2**31), 2**31 - 1)


@st.composite
def markers(draw: st.DrawFn) -> Marker:
    m = Marker(
        ns=draw(st.sampled_from(["objects", "labels", ""]) | text_st),
        id=draw(int32_st),
        type=draw(int32_st),
        action=draw(int32_st),
        frame_locked=draw(st.booleans()),
        text=draw(text_st),
        texture_resource=draw(text_st),
        mesh_resource=draw(text_st),
        mesh_use_embedded_materials=draw(st.booleans()),
    )
    m.header.frame_id = draw(st.sampled_from(["map", "odom"]) | text_st)
    m.header.stamp = Time(sec=draw(int32_st), nanosec=draw(st.integers(0, 2**32 - 1)))
    for obj in (m.pose.position, m.pose.orientation, m.scale):
        for axis in ("x", "y", "z"):
            setattr(obj, axis, draw(float_st))
    m.pose.orientation.w = draw(float_st)
    point = st.builds(Point, x=float_st, y=float_st, z=float_st)
    m.points = draw(st.lists(point, max_size=3))
    m.colors = draw(st.lists(st.builds(ColorRGBA, r=st.floats(0, 1)), max_size=3))
    m.uv_coordinates = draw(st.lists(st.builds(UVCoordinate, u=st.floats(0, 1)), max_size=3))
    m.texture.header.frame_id = draw(text_st)
    m.texture.format = draw(text_st)
    m.texture.data = draw(st.binary(max_size=9))
    m.mesh_file = MeshFile(filename=draw(text_st), data=draw(st.binary(max_size=9)))
    return m


@settings(max_examples=150, deadline=None)
@given(batch=st.lists(markers(), max_size=6))
def test_random_markers_match_rclpy(batch: list[Marker]) -> None:
    mc.warm_up_marker_parser()
    assert_matches_rclpy(_serialize(batch))


# --- malformed input ----------------------------------------------------------------------


def _small_message() -> bytes:
    return _serialize([_marker(extras=True, text="hi", points=2), _marker(marker_id=2)])


def test_every_truncation_raises(kernel: str) -> None:
    data = _small_message()
    mc.parse_marker_array(data)
    for cut in range(len(data)):
        with pytest.raises(AdapterError, match="MarkerArray CDR"):
            mc.parse_marker_array(data[:cut])


def test_trailing_padding_accepted_garbage_rejected() -> None:
    data = _small_message()
    assert len(mc.parse_marker_array(data + b"\x00" * mc.MAX_TRAILING_PADDING)) == 2
    with pytest.raises(AdapterError, match="after the last marker"):
        mc.parse_marker_array(data + b"\x00" * (mc.MAX_TRAILING_PADDING + 1))


def _with_u32(data: bytes, at: int, value: int) -> bytes:
    return data[:at] + struct.pack("<I", value) + data[at + 4 :]


@pytest.mark.parametrize("value", [2**32 - 1, 2**31, 1_000])
def test_counts_and_lengths_beyond_the_buffer_raise(kernel: str, value: int) -> None:
    data = _serialize([_marker(frame_id="abc", text="hello", points=1)])
    # pose (56), scale (24), color (16), lifetime (8), frame_locked (1), padding (3): count
    points_at = data.index(struct.pack("<d", 2.5)) + 108  # pose.position.x = 2.5 for id 1
    assert data[points_at : points_at + 4] == struct.pack("<I", 1)
    cases = {
        "marker count": 4,
        "frame_id length": data.index(b"abc\x00") - 4,
        "text length": data.index(b"hello\x00") - 4,
        "points count": points_at,
    }
    for what, at in cases.items():
        with pytest.raises(AdapterError, match="exceed|cannot fit"):
            mc.parse_marker_array(_with_u32(data, at, value))
            pytest.fail(f"{what} = {value} was accepted")


@pytest.mark.parametrize("representation", [b"\x00\x00", b"\x00\x02", b"\x00\x03", b"\x00\x07"])
def test_other_representations_are_refused(representation: bytes) -> None:
    data = representation + _small_message()[2:]
    assert not mc.supports_representation(data)
    with pytest.raises(AdapterError, match="representation"):
        mc.parse_marker_array(data)


@pytest.mark.parametrize("data", [b"", b"\x00", b"\x00\x01\x00\x00", b"\x00\x01\x00\x00\x01\x00"])
def test_too_short_raises(data: bytes) -> None:
    with pytest.raises(AdapterError, match="MarkerArray CDR"):
        mc.parse_marker_array(data)


def test_supported_representation_and_memoryview_input() -> None:
    data = _small_message()
    assert mc.supports_representation(data) and mc.supports_representation(memoryview(data))
    assert mc.parse_marker_array(memoryview(data)).id.tolist() == [1, 2]
    assert mc.parse_marker_array(bytearray(data)).id.tolist() == [1, 2]


# --- timing (not a test) ------------------------------------------------------------------


def _best_ms(func, repeat: int) -> float:
    best = math.inf
    for _ in range(repeat):
        start = time.perf_counter()
        func()
        best = min(best, time.perf_counter() - start)
    return best * 1e3


def _benchmark() -> None:
    start = time.perf_counter()
    backend = mc.warm_up_marker_parser()
    print(f"parser backend {backend}, warm-up {time.perf_counter() - start:.2f} s")
    for count in (200, 2_000, 10_000):
        agents = [Agent(k, 0.5 * k, (k % 7) - 3.0, 10.0, 4.5, 1.8) for k in range(count)]
        data = serialize_message(encode_objects(agents, FRAME, STAMP))
        parse = _best_ms(lambda: mc.parse_marker_array(data), 20)
        rclpy_ms = _best_ms(lambda: deserialize_message(data, MarkerArray), 3)
        print(
            f"{count:6d} markers ({len(data) / 1e6:.2f} MB): parse {parse:8.3f} ms, "
            f"rclpy {rclpy_ms:8.1f} ms, x{rclpy_ms / parse:.0f}"
        )


if __name__ == "__main__":
    sys.exit(_benchmark())

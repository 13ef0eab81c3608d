"""Fixtures for the log tests: ROS 2 bags written with the ROS 2 encoder (the shared data: tests/conftest.py)."""

from __future__ import annotations

from pathlib import Path

import pytest


# The ROS 2 message definitions as rosbag2 stores them: the type, then each nested type after a separator.
_SEPARATOR = "=" * 80 + "\n"
_HEADER = (
    _SEPARATOR + "MSG: std_msgs/Header\n"
    "builtin_interfaces/Time stamp\n"
    "string frame_id\n"
    + _SEPARATOR + "MSG: builtin_interfaces/Time\n"
    "int32 sec\n"
    "uint32 nanosec\n"
)
MSG_DEFINITIONS = {
    "sensor_msgs/msg/JointState": (
        "std_msgs/Header header\n"
        "string[] name\n"
        "float64[] position\n"
        "float64[] velocity\n"
        "float64[] effort\n" + _HEADER
    ),
    "sensor_msgs/msg/CompressedImage": (
        "std_msgs/Header header\n"
        "string format\n"
        "uint8[] data\n" + _HEADER
    ),
    "sensor_msgs/msg/Image": (
        "std_msgs/Header header\n"
        "uint32 height\n"
        "uint32 width\n"
        "string encoding\n"
        "uint8 is_bigendian\n"
        "uint32 step\n"
        "uint8[] data\n" + _HEADER
    ),
    "std_msgs/msg/String": "string data\n",
}


@pytest.fixture(scope="session")
def msg_definitions() -> dict[str, str]:
    """ROS 2 type name → its message definition text, nested types included."""
    return dict(MSG_DEFINITIONS)


@pytest.fixture
def write_bag(tmp_path):
    """write_bag(name, records) -> Path: a rosbag2 MCAP of (topic, ros type, message dict, log time ns)."""
    from mcap_ros2.writer import Writer

    def write(name: str, records) -> Path:
        path = tmp_path / name
        with open(path, "wb") as f:
            writer = Writer(f)
            schemas = {}
            for topic, ros_type, message, log_time in records:
                if ros_type not in schemas:
                    schemas[ros_type] = writer.register_msgdef(ros_type, MSG_DEFINITIONS[ros_type])
                writer.write_message(topic, schemas[ros_type], message, log_time=log_time)
            writer.finish()
        return path

    return write

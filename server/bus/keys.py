"""Every key on the bus: name, ROS 2 message type, direction and rate — the one table.

Keys mirror the dVRK's ROS 2 CRTK topic names without the leading slash, exactly as
`zenoh-bridge-ros2dds` maps them, so a real dVRK joins by running the bridge next to it.
Simulator-only services live under `sim/` and are zenoh queryables.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from houston.core.bench import ARM_NAMES


class Direction(Enum):
    FROM_ROBOT = "robot -> controller"
    TO_ROBOT = "controller -> robot"
    SIM_SERVICE = "sim queryable"


@dataclass(frozen=True)
class BusKey:
    """One key: its name (`{arm}` is replaced by PSM1/PSM2), type, direction, nominal rate (Hz)."""

    name: str
    msg_type: str
    direction: Direction
    rate_hz: float | None
    doc: str
    reply_type: str | None = None

    def for_arm(self, arm: str) -> str:
        """The concrete key for one arm."""
        return self.name.format(arm=arm)


JOINT_STATE = "sensor_msgs/msg/JointState"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
IMAGE = "sensor_msgs/msg/Image"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
OPERATING_STATE = "crtk_msgs/msg/OperatingState"
STRING_STAMPED = "crtk_msgs/msg/StringStamped"

ARM_KEYS: tuple[BusKey, ...] = (
    BusKey("{arm}/measured_js", JOINT_STATE, Direction.FROM_ROBOT, 100, "encoder joints (6)"),
    BusKey("{arm}/setpoint_js", JOINT_STATE, Direction.FROM_ROBOT, 100, "commanded joints (6)"),
    BusKey("{arm}/measured_cp", POSE_STAMPED, Direction.FROM_ROBOT, 100, "encoder tool pose, world frame"),
    BusKey(
        "{arm}/local/measured_cp",
        POSE_STAMPED,
        Direction.FROM_ROBOT,
        100,
        "encoder tool pose, PSM base frame",
    ),
    BusKey("{arm}/setpoint_cp", POSE_STAMPED, Direction.FROM_ROBOT, 100, "commanded tool pose, world frame"),
    BusKey("{arm}/jaw/measured_js", JOINT_STATE, Direction.FROM_ROBOT, 100, "jaw opening (1)"),
    BusKey("{arm}/operating_state", OPERATING_STATE, Direction.FROM_ROBOT, 100, "state and is_busy"),
    BusKey("{arm}/servo_jp", JOINT_STATE, Direction.TO_ROBOT, None, "small joint step"),
    BusKey("{arm}/move_jp", JOINT_STATE, Direction.TO_ROBOT, None, "joint trajectory"),
    BusKey("{arm}/servo_cp", POSE_STAMPED, Direction.TO_ROBOT, None, "small Cartesian step"),
    BusKey("{arm}/move_cp", POSE_STAMPED, Direction.TO_ROBOT, None, "Cartesian trajectory"),
    BusKey("{arm}/jaw/servo_jp", JOINT_STATE, Direction.TO_ROBOT, None, "jaw step"),
    BusKey("{arm}/jaw/move_jp", JOINT_STATE, Direction.TO_ROBOT, None, "jaw trajectory"),
    BusKey("{arm}/state_command", STRING_STAMPED, Direction.TO_ROBOT, None, "enable / disable / home / hold"),
)

# Camera name in HOUSTON -> topic prefix on the bus.
CAMERA_TOPICS: dict[str, str] = {
    "stereo_left": "stereo/left",
    "stereo_right": "stereo/right",
    "overhead": "overhead",
}

CAMERA_KEYS: tuple[BusKey, ...] = (
    *(
        key
        for prefix in CAMERA_TOPICS.values()
        for key in (
            BusKey(f"{prefix}/image_raw", IMAGE, Direction.FROM_ROBOT, 30, "rectified RGB image (rgb8)"),
            BusKey(f"{prefix}/camera_info", CAMERA_INFO, Direction.FROM_ROBOT, 1, "calibration"),
        )
    ),
    BusKey("stereo/depth", IMAGE, Direction.FROM_ROBOT, 30, "stereo depth of the left camera (32FC1, m)"),
)

CLOCK = BusKey("clock", "rosgraph_msgs/msg/Clock", Direction.FROM_ROBOT, 100, "simulated time")

SIM_KEYS: tuple[BusKey, ...] = (
    BusKey(
        "sim/reset",
        "houston_msgs/msg/SimReset",
        Direction.SIM_SERVICE,
        None,
        "start a trial",
        "houston_msgs/msg/SimReply",
    ),
    BusKey(
        "sim/step",
        "houston_msgs/msg/SimStep",
        Direction.SIM_SERVICE,
        None,
        "advance sim time",
        "houston_msgs/msg/SimReply",
    ),
    BusKey(
        "sim/ground_truth", "", Direction.SIM_SERVICE, None, "scorer only", "houston_msgs/msg/SimGroundTruth"
    ),
    BusKey(
        "sim/diagnostics",
        "",
        Direction.SIM_SERVICE,
        None,
        "commands dropped",
        "houston_msgs/msg/NodeDiagnostics",
    ),
)

# The liveliness token the simulator node declares while it runs.
SIM_ALIVE_TOKEN = "houston/alive/sim"


def all_keys() -> list[tuple[str, BusKey]]:
    """Every concrete key with its entry, arms expanded."""
    out = [(k.for_arm(arm), k) for arm in ARM_NAMES for k in ARM_KEYS]
    out += [(k.name, k) for k in (*CAMERA_KEYS, CLOCK, *SIM_KEYS)]
    return out


def key_table_markdown() -> str:
    """The table as Markdown (for the docs and `houston keys`)."""
    rows = ["| key | type | direction | rate |", "|---|---|---|---|"]
    for k in (*ARM_KEYS, *CAMERA_KEYS, CLOCK, *SIM_KEYS):
        msg = k.msg_type or "(no payload)"
        if k.reply_type:
            msg += f" -> {k.reply_type}"
        rate = f"{k.rate_hz:g} Hz" if k.rate_hz else ""
        rows.append(f"| `{k.name}` | {msg} | {k.direction.value} | {rate} |")
    return "\n".join(rows)

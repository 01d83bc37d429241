"""Every key on the bus: name, ROS 2 message type, direction and rate — the one table.

Keys mirror the dVRK's ROS 2 CRTK topic names without the leading slash, exactly as
`zenoh-bridge-ros2dds` maps them, so a real dVRK joins by running the bridge next to it.
Simulator-only services live under `sim/` and are zenoh queryables.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from houston.core.bench import ARM_NAMES

__all__ = [
    "ARM_KEYS",
    "CAMERA_INFO",
    "CAMERA_KEYS",
    "CAMERA_TOPICS",
    "CLOCK",
    "IMAGE",
    "JAW_MEASURED_JS",
    "JAW_MOVE_JP",
    "JAW_SERVO_JP",
    "JOINT_STATE",
    "LOCAL_MEASURED_CP",
    "MEASURED_CP",
    "MEASURED_JS",
    "MOVE_CP",
    "MOVE_JP",
    "OPERATING_STATE",
    "OPERATING_STATE_KEY",
    "POSE_STAMPED",
    "SERVO_CP",
    "SERVO_JP",
    "SETPOINT_CP",
    "SETPOINT_JS",
    "SIM_ALIVE_TOKEN",
    "SIM_KEYS",
    "SIM_RENDER",
    "STATE_COMMAND",
    "STEREO_DEPTH",
    "STRING_STAMPED",
    "BusKey",
    "Direction",
    "all_keys",
    "arm_suffix",
    "image_key",
    "info_key",
    "key_table_markdown",
]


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

MEASURED_JS = BusKey("{arm}/measured_js", JOINT_STATE, Direction.FROM_ROBOT, 100, "encoder joints (6)")
SETPOINT_JS = BusKey("{arm}/setpoint_js", JOINT_STATE, Direction.FROM_ROBOT, 100, "commanded joints (6)")
MEASURED_CP = BusKey(
    "{arm}/measured_cp", POSE_STAMPED, Direction.FROM_ROBOT, 100, "encoder tool pose, world frame"
)
LOCAL_MEASURED_CP = BusKey(
    "{arm}/local/measured_cp", POSE_STAMPED, Direction.FROM_ROBOT, 100, "encoder tool pose, PSM base frame"
)
SETPOINT_CP = BusKey(
    "{arm}/setpoint_cp", POSE_STAMPED, Direction.FROM_ROBOT, 100, "commanded tool pose, world frame"
)
JAW_MEASURED_JS = BusKey("{arm}/jaw/measured_js", JOINT_STATE, Direction.FROM_ROBOT, 100, "jaw opening (1)")
OPERATING_STATE_KEY = BusKey(
    "{arm}/operating_state", OPERATING_STATE, Direction.FROM_ROBOT, 100, "state and is_busy"
)
SERVO_JP = BusKey("{arm}/servo_jp", JOINT_STATE, Direction.TO_ROBOT, None, "small joint step")
MOVE_JP = BusKey("{arm}/move_jp", JOINT_STATE, Direction.TO_ROBOT, None, "joint trajectory")
SERVO_CP = BusKey("{arm}/servo_cp", POSE_STAMPED, Direction.TO_ROBOT, None, "small Cartesian step")
MOVE_CP = BusKey("{arm}/move_cp", POSE_STAMPED, Direction.TO_ROBOT, None, "Cartesian trajectory")
JAW_SERVO_JP = BusKey("{arm}/jaw/servo_jp", JOINT_STATE, Direction.TO_ROBOT, None, "jaw step")
JAW_MOVE_JP = BusKey("{arm}/jaw/move_jp", JOINT_STATE, Direction.TO_ROBOT, None, "jaw trajectory")
STATE_COMMAND = BusKey(
    "{arm}/state_command", STRING_STAMPED, Direction.TO_ROBOT, None, "enable / disable / home / hold"
)

ARM_KEYS: tuple[BusKey, ...] = (
    MEASURED_JS,
    SETPOINT_JS,
    MEASURED_CP,
    LOCAL_MEASURED_CP,
    SETPOINT_CP,
    JAW_MEASURED_JS,
    OPERATING_STATE_KEY,
    SERVO_JP,
    MOVE_JP,
    SERVO_CP,
    MOVE_CP,
    JAW_SERVO_JP,
    JAW_MOVE_JP,
    STATE_COMMAND,
)

# Camera name in HOUSTON -> topic prefix on the bus.
CAMERA_TOPICS: dict[str, str] = {
    "stereo_left": "stereo/left",
    "stereo_right": "stereo/right",
    "overhead": "overhead",
}


def image_key(camera: str) -> str:
    """The image key of a camera (`stereo_left` -> `stereo/left/image_raw`)."""
    return f"{CAMERA_TOPICS[camera]}/image_raw"


def info_key(camera: str) -> str:
    """The calibration key of a camera (`stereo_left` -> `stereo/left/camera_info`)."""
    return f"{CAMERA_TOPICS[camera]}/camera_info"


def arm_suffix(key: BusKey) -> str:
    """An arm key's name below the arm (`{arm}/jaw/move_jp` -> `jaw/move_jp`)."""
    return key.name.removeprefix("{arm}/")


STEREO_DEPTH = BusKey(
    "stereo/depth", IMAGE, Direction.FROM_ROBOT, 30, "stereo depth of the left camera (32FC1, m)"
)

CAMERA_KEYS: tuple[BusKey, ...] = (
    *(
        key
        for camera in CAMERA_TOPICS
        for key in (
            BusKey(image_key(camera), IMAGE, Direction.FROM_ROBOT, 30, "rectified RGB image (rgb8)"),
            BusKey(info_key(camera), CAMERA_INFO, Direction.FROM_ROBOT, 1, "calibration"),
        )
    ),
    STEREO_DEPTH,
)

CLOCK = BusKey("clock", "rosgraph_msgs/msg/Clock", Direction.FROM_ROBOT, 100, "simulated time")

SIM_RENDER = BusKey(
    "sim/render",
    "houston_msgs/msg/RenderRequest",
    Direction.SIM_SERVICE,
    None,
    "a camera window now",
    IMAGE,
)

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
    SIM_RENDER,
    BusKey(
        "sim/plate",
        "houston_msgs/msg/SimPlate",
        Direction.SIM_SERVICE,
        None,
        "calibration plate in or out of the jaws",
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

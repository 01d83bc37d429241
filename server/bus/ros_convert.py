"""Conversions between HOUSTON's arrays/dataclasses and ROS 2 message objects (one place)."""

from __future__ import annotations

import math
from typing import Any

import cv2
import numpy as np

from houston.core.errors import HoustonError
from houston.core.interfaces import CameraInfo
from houston.core.transforms import R_to_quat_xyzw, make_T, quat_xyzw_to_R
from houston.server.bus.cdr import msg_class


class MessageContentError(HoustonError):
    """A well-formed message whose content is unusable (NaN, wrong sizes, bad encoding)."""


def header(stamp_s: float, frame_id: str = "") -> Any:
    """std_msgs/Header at time `stamp_s` (s)."""
    sec = math.floor(stamp_s)
    nanosec = min(round((stamp_s - sec) * 1e9), 999_999_999)
    Time = msg_class("builtin_interfaces/msg/Time")
    return msg_class("std_msgs/msg/Header")(stamp=Time(sec=int(sec), nanosec=int(nanosec)), frame_id=frame_id)


def stamp_s(hdr: Any) -> float:
    """Seconds of a std_msgs/Header's stamp."""
    return hdr.stamp.sec + hdr.stamp.nanosec * 1e-9


def pose_msg(T: np.ndarray) -> Any:
    """geometry_msgs/Pose of a (4, 4) transform."""
    x, y, z, w = R_to_quat_xyzw(T[:3, :3])
    Point, Quaternion = msg_class("geometry_msgs/msg/Point"), msg_class("geometry_msgs/msg/Quaternion")
    return msg_class("geometry_msgs/msg/Pose")(
        position=Point(x=float(T[0, 3]), y=float(T[1, 3]), z=float(T[2, 3])),
        orientation=Quaternion(x=float(x), y=float(y), z=float(z), w=float(w)),
    )


def pose_stamped_msg(T: np.ndarray, stamp: float, frame_id: str) -> Any:
    """geometry_msgs/PoseStamped of a (4, 4) transform in frame `frame_id`."""
    return msg_class("geometry_msgs/msg/PoseStamped")(header=header(stamp, frame_id), pose=pose_msg(T))


def T_from_pose(pose: Any) -> np.ndarray:
    """(4, 4) transform of a geometry_msgs/Pose; MessageContentError if not finite or not a
    unit quaternion."""
    p, o = pose.position, pose.orientation
    values = np.array([p.x, p.y, p.z, o.x, o.y, o.z, o.w], dtype=float)
    if not np.all(np.isfinite(values)):
        raise MessageContentError("pose is not finite")
    q = values[3:]
    if abs(np.linalg.norm(q) - 1.0) > 1e-3:
        raise MessageContentError(f"pose orientation is not a unit quaternion (norm {np.linalg.norm(q):.4f})")
    return make_T(quat_xyzw_to_R(q), values[:3])


def joint_state_msg(names: tuple[str, ...], positions: np.ndarray, stamp: float, frame_id: str = "") -> Any:
    """sensor_msgs/JointState with positions only."""
    return msg_class("sensor_msgs/msg/JointState")(
        header=header(stamp, frame_id),
        name=list(names),
        position=np.asarray(positions, dtype=np.float64),
        velocity=np.zeros(0, dtype=np.float64),
        effort=np.zeros(0, dtype=np.float64),
    )


def positions_from_joint_state(msg: Any, expected: int) -> np.ndarray:
    """Positions (expected,) of a JointState; MessageContentError on the wrong count."""
    position = np.array(msg.position, dtype=float)
    if position.shape != (expected,):
        raise MessageContentError(f"JointState has {position.size} positions, expected {expected}")
    return position


def image_msg(rgb: np.ndarray, stamp: float, frame_id: str) -> Any:
    """sensor_msgs/Image (rgb8) of an (H, W, 3) uint8 array."""
    h, w = rgb.shape[:2]
    return msg_class("sensor_msgs/msg/Image")(
        header=header(stamp, frame_id),
        height=h,
        width=w,
        encoding="rgb8",
        is_bigendian=0,
        step=3 * w,
        data=np.ascontiguousarray(rgb, dtype=np.uint8).reshape(-1),
    )


def depth_image_msg(depth_m: np.ndarray, stamp: float, frame_id: str) -> Any:
    """sensor_msgs/Image (32FC1, metres) of an (H, W) depth array."""
    h, w = depth_m.shape
    data = np.ascontiguousarray(depth_m, dtype="<f4").view(np.uint8).reshape(-1)
    return msg_class("sensor_msgs/msg/Image")(
        header=header(stamp, frame_id),
        height=h,
        width=w,
        encoding="32FC1",
        is_bigendian=0,
        step=4 * w,
        data=data,
    )


def depth_from_image(msg: Any) -> np.ndarray:
    """(H, W) float32 depth (m) of a 32FC1 sensor_msgs/Image."""
    if msg.encoding != "32FC1" or msg.step != 4 * msg.width or len(msg.data) != msg.step * msg.height:
        raise MessageContentError(f"depth image must be 32FC1 of {msg.width}x{msg.height}")
    return np.asarray(msg.data, dtype=np.uint8).view("<f4").reshape(msg.height, msg.width)


def rgb_from_image(msg: Any) -> np.ndarray:
    """(H, W, 3) uint8 array of an rgb8 or bgr8 sensor_msgs/Image."""
    if msg.encoding not in ("rgb8", "bgr8"):
        raise MessageContentError(f"image encoding {msg.encoding!r} is not rgb8 or bgr8")
    if msg.step != 3 * msg.width or len(msg.data) != msg.step * msg.height:
        raise MessageContentError(
            f"image of {msg.width}x{msg.height} has {len(msg.data)} bytes, step {msg.step}"
        )
    rgb = np.asarray(msg.data, dtype=np.uint8).reshape(msg.height, msg.width, 3)
    return rgb[:, :, ::-1].copy() if msg.encoding == "bgr8" else rgb


def camera_info_msg(info: CameraInfo, stamp: float) -> Any:
    """sensor_msgs/CameraInfo of a CameraInfo."""
    RegionOfInterest = msg_class("sensor_msgs/msg/RegionOfInterest")
    return msg_class("sensor_msgs/msg/CameraInfo")(
        header=header(stamp, info.frame_id),
        height=info.height,
        width=info.width,
        distortion_model=info.distortion_model,
        d=np.asarray(info.D, dtype=np.float64),
        k=np.asarray(info.K, dtype=np.float64).reshape(9),
        r=np.asarray(info.R, dtype=np.float64).reshape(9),
        p=np.asarray(info.P, dtype=np.float64).reshape(12),
        binning_x=0,
        binning_y=0,
        roi=RegionOfInterest(x_offset=0, y_offset=0, height=0, width=0, do_rectify=False),
    )


def camera_info_from_msg(msg: Any) -> CameraInfo:
    """CameraInfo of a sensor_msgs/CameraInfo."""
    P = np.asarray(msg.p, dtype=float).reshape(3, 4)
    K = np.asarray(msg.k, dtype=float).reshape(3, 3)
    if not (np.all(np.isfinite(P)) and P[0, 0] > 0):
        raise MessageContentError("camera_info projection matrix is not usable")
    return CameraInfo(
        int(msg.width),
        int(msg.height),
        K,
        P,
        msg.header.frame_id,
        np.asarray(msg.d, dtype=float),
        np.asarray(msg.r, dtype=float).reshape(3, 3),
        msg.distortion_model,
    )


def operating_state_msg(state: str, busy: bool, stamp: float) -> Any:
    """crtk_msgs/OperatingState."""
    return msg_class("crtk_msgs/msg/OperatingState")(
        header=header(stamp), state=state, is_homed=True, is_busy=bool(busy)
    )


def string_msg(text: str) -> Any:
    """std_msgs/String."""
    return msg_class("std_msgs/msg/String")(data=text)


def compressed_image_msg(rgb: np.ndarray, stamp: float, frame_id: str, quality: int = 90) -> Any:
    """sensor_msgs/CompressedImage (jpeg) of an (H, W, 3) uint8 RGB array."""
    ok, data = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        raise MessageContentError("cannot JPEG-encode the image")
    return msg_class("sensor_msgs/msg/CompressedImage")(
        header=header(stamp, frame_id), format="jpeg", data=data.reshape(-1)
    )


def rgb_from_compressed(msg: Any) -> np.ndarray:
    """(H, W, 3) uint8 RGB of a sensor_msgs/CompressedImage."""
    bgr = cv2.imdecode(np.asarray(msg.data, dtype=np.uint8), cv2.IMREAD_COLOR)
    if bgr is None:
        raise MessageContentError(f"cannot decode a {msg.format!r} compressed image")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


_CLOUD_DTYPE = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("inlier", "u1")])


def point_cloud_msg(points: np.ndarray, inlier: np.ndarray, stamp: float, frame_id: str) -> Any:
    """sensor_msgs/PointCloud2 of points (N, 3) (float32 x, y, z) with a uint8 `inlier` field."""
    PointField = msg_class("sensor_msgs/msg/PointField")
    rows = np.zeros(len(points), _CLOUD_DTYPE)
    for i, axis in enumerate("xyz"):
        rows[axis] = points[:, i]
    rows["inlier"] = inlier
    fields = [
        PointField(name=a, offset=4 * i, datatype=PointField.FLOAT32, count=1) for i, a in enumerate("xyz")
    ]
    fields.append(PointField(name="inlier", offset=12, datatype=PointField.UINT8, count=1))
    return msg_class("sensor_msgs/msg/PointCloud2")(
        header=header(stamp, frame_id),
        height=1,
        width=len(points),
        fields=fields,
        is_bigendian=False,
        point_step=_CLOUD_DTYPE.itemsize,
        row_step=_CLOUD_DTYPE.itemsize * len(points),
        data=rows.view(np.uint8).reshape(-1),
        is_dense=True,
    )


def cloud_from_msg(msg: Any) -> tuple[np.ndarray, np.ndarray]:
    """Points (N, 3) float32 and inlier mask (N,) of a cloud written by `point_cloud_msg`."""
    if msg.point_step != _CLOUD_DTYPE.itemsize or len(msg.data) != msg.point_step * msg.width * msg.height:
        raise MessageContentError("point cloud is not x, y, z float32 + inlier uint8")
    rows = np.asarray(msg.data, dtype=np.uint8).view(_CLOUD_DTYPE)
    return np.column_stack([rows["x"], rows["y"], rows["z"]]), rows["inlier"].astype(bool)

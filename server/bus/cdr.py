"""ROS 2 messages in CDR, without ROS: the Humble typestore plus HOUSTON's own types.

Payloads are byte-for-byte what a ROS 2 node publishes: a 4-byte encapsulation header
(`00 01 00 00`, little-endian CDR) followed by the CDR body. Project and CRTK types are declared
once as `.msg` text in `server/bus/msg/` (file name `package__Type.msg`) and registered here.
"""

from __future__ import annotations

from functools import cache
from importlib import resources
from typing import Any

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from houston.core.errors import HoustonError, Interrupted

__all__ = ["BusDecodeError", "decode", "encode", "msg_class", "typestore"]


class BusDecodeError(HoustonError):
    """A payload is not a valid CDR message of the expected type."""


@cache
def typestore() -> Typestore:
    """The ROS 2 Humble typestore with the crtk_msgs and houston_msgs types registered."""
    store = get_typestore(Stores.ROS2_HUMBLE)
    types: dict[str, Any] = {}
    msg_dir = resources.files("houston.server.bus").joinpath("msg")
    for entry in sorted(msg_dir.iterdir(), key=lambda e: e.name):
        if not entry.name.endswith(".msg"):
            continue
        package, name = entry.name.removesuffix(".msg").split("__")
        types.update(get_types_from_msg(entry.read_text(), f"{package}/msg/{name}"))
    store.register(types)
    return store


def msg_class(typename: str) -> Any:
    """The dataclass of a message type, e.g. `geometry_msgs/msg/PoseStamped`."""
    try:
        return typestore().types[typename]
    except KeyError:
        raise HoustonError(f"unknown message type {typename!r}") from None


def encode(message: Any) -> bytes:
    """CDR bytes (with encapsulation header) of a message object."""
    return bytes(typestore().serialize_cdr(message, message.__msgtype__))


def decode(payload: bytes | memoryview, typename: str) -> Any:
    """The message object in `payload`; raises BusDecodeError if it is not a `typename`."""
    data = bytes(payload)
    if len(data) < 4 or data[0] != 0 or data[1] not in (0, 1):
        raise BusDecodeError(f"{typename}: payload has no CDR encapsulation header")
    try:
        return typestore().deserialize_cdr(data, typename)
    except Interrupted:
        raise  # Ctrl-C or SIGTERM arrived while decoding: an interrupt, not a bad message
    except Exception as exc:  # rosbags raises assorted errors on truncated or garbled data
        raise BusDecodeError(f"{typename}: malformed payload ({type(exc).__name__}: {exc})") from None

"""A subscription whose callback also gets the sending publisher's GID: `GidSubscription`.

rclpy (Jazzy, 7.1.x) does not pass the publisher GID to Python: its `take_message` returns only
source_timestamp, received_timestamp and the two sequence numbers of rmw_message_info_t (`publisher_gid` is
added to rclpy's MessageInfo in Rolling only, ros2/rclpy#1465/#1466). rmw_fastrtps does fill it (the DDS
writer GUID of the sample), so this module takes the message itself with rcl's C API through ctypes:

    rcl_take_serialized_message(subscription, &serialized, &message_info, NULL)

on the rcl_subscription_t of an ordinary rclpy subscription (`handle.pointer`), then deserializes the CDR with
rclpy.serialization. The GID is the same 16 bytes as `TopicEndpointInfo.endpoint_gid` of that publisher in
the graph (`Node.get_publishers_info_by_topic`), so a sender can be named.

How it plugs into rclpy without touching the executor: the subscription is created in `ManualTakeGroup`, a
callback group that never lets an executor run it (so no executor takes its messages), and a `Waitable` in
the node's default group adds that subscription to the executor's wait set, takes with the GID and runs the
callback. Any rclpy executor works (waitables are its public extension point, as actions use).

The serialized buffer is allocated once (it grows, rcutils-allocated, if a message needs more).
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable
from typing import Any

from rclpy.callback_groups import CallbackGroup
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message
from rclpy.waitable import NumberOfEntities, Waitable

RMW_GID_STORAGE_SIZE = 16  # rmw/types.h (Jazzy)
RCL_RET_OK = 0
RCL_RET_SUBSCRIPTION_TAKE_FAILED = 401  # rcl/types.h
INITIAL_CAPACITY_BYTES = 4096


class _Allocator(ctypes.Structure):  # rcutils_allocator_t
    _fields_ = [
        ("allocate", ctypes.c_void_p),
        ("deallocate", ctypes.c_void_p),
        ("reallocate", ctypes.c_void_p),
        ("zero_allocate", ctypes.c_void_p),
        ("state", ctypes.c_void_p),
    ]


class _SerializedMessage(ctypes.Structure):  # rcutils_uint8_array_t = rcl_serialized_message_t
    _fields_ = [
        ("buffer", ctypes.POINTER(ctypes.c_uint8)),
        ("buffer_length", ctypes.c_size_t),
        ("buffer_capacity", ctypes.c_size_t),
        ("allocator", _Allocator),
    ]


class _Gid(ctypes.Structure):  # rmw_gid_t
    _fields_ = [
        ("implementation_identifier", ctypes.c_char_p),
        ("data", ctypes.c_uint8 * RMW_GID_STORAGE_SIZE),
    ]


class _MessageInfo(ctypes.Structure):  # rmw_message_info_t
    _fields_ = [
        ("source_timestamp", ctypes.c_int64),
        ("received_timestamp", ctypes.c_int64),
        ("publication_sequence_number", ctypes.c_uint64),
        ("reception_sequence_number", ctypes.c_uint64),
        ("publisher_gid", _Gid),
        ("from_intra_process", ctypes.c_bool),
    ]


def _rcl() -> ctypes.CDLL:
    """librcl and librcutils as already loaded by rclpy (same soname: dlopen returns the loaded copy)."""
    rcl = ctypes.CDLL("librcl.so")
    rcl.rcl_take_serialized_message.argtypes = [
        ctypes.c_void_p, ctypes.POINTER(_SerializedMessage), ctypes.POINTER(_MessageInfo), ctypes.c_void_p
    ]
    rcl.rcl_take_serialized_message.restype = ctypes.c_int
    return rcl


def _rcutils() -> ctypes.CDLL:
    rcutils = ctypes.CDLL("librcutils.so")
    rcutils.rcutils_get_default_allocator.restype = _Allocator
    rcutils.rcutils_uint8_array_init.argtypes = [
        ctypes.POINTER(_SerializedMessage), ctypes.c_size_t, ctypes.POINTER(_Allocator)
    ]
    rcutils.rcutils_uint8_array_init.restype = ctypes.c_int
    rcutils.rcutils_uint8_array_fini.argtypes = [ctypes.POINTER(_SerializedMessage)]
    rcutils.rcutils_uint8_array_fini.restype = ctypes.c_int
    rcutils.rcutils_reset_error.argtypes = []
    rcutils.rcutils_reset_error.restype = None
    return rcutils


class ManualTakeGroup(CallbackGroup):
    """A callback group no executor runs: its subscriptions are taken by their owner (GidSubscription)."""

    def can_execute(self, entity) -> bool:
        return False

    def beginning_execution(self, entity) -> bool:
        return False

    def ending_execution(self, entity) -> None:
        pass


class GidSubscription(Waitable):
    """Subscribe `topic`; `callback(msg, publisher_gid)` runs in the node's default callback group, with the
    16-byte GID (bytes) of the publisher that sent `msg`.

    `subscription` is the underlying rclpy Subscription (for get_publisher_count()); `take()` takes one
    message now (None if none is queued), e.g. to drain the queue from a timer.
    """

    def __init__(
        self, node: Node, msg_type: type, topic: str, callback: Callable[[Any, bytes], None], qos: QoSProfile
    ) -> None:
        super().__init__(node.default_callback_group)
        self._rcl, self._rcutils = _rcl(), _rcutils()
        self._msg_type = msg_type
        self._callback = callback
        self.subscription = node.create_subscription(
            msg_type, topic, lambda _msg: None, qos, callback_group=ManualTakeGroup(), raw=True
        )
        self._serialized = _SerializedMessage()
        self._allocator = self._rcutils.rcutils_get_default_allocator()
        ret = self._rcutils.rcutils_uint8_array_init(
            ctypes.byref(self._serialized), INITIAL_CAPACITY_BYTES, ctypes.byref(self._allocator)
        )
        if ret != RCL_RET_OK:
            raise MemoryError(f"rcutils_uint8_array_init failed ({ret})")
        self._info = _MessageInfo()
        self._index: int | None = None
        self._ready = False
        node.add_waitable(self)

    # ------------------------------------------------------------------------ taking
    def take(self) -> tuple[Any, bytes] | None:
        """One message and its publisher's GID, or None if none is queued."""
        handle = self.subscription.handle
        with handle:
            ret = self._rcl.rcl_take_serialized_message(
                handle.pointer, ctypes.byref(self._serialized), ctypes.byref(self._info), None
            )
        if ret == RCL_RET_SUBSCRIPTION_TAKE_FAILED:
            return None
        if ret != RCL_RET_OK:
            self._rcutils.rcutils_reset_error()  # rcl_reset_error is this macro
            topic = self.subscription.topic_name
            raise RuntimeError(f"rcl_take_serialized_message failed ({ret}) on {topic}")
        data = ctypes.string_at(self._serialized.buffer, self._serialized.buffer_length)
        gid = bytes(self._info.publisher_gid.data)
        return deserialize_message(data, self._msg_type), gid

    def destroy(self) -> None:
        """Free the buffer (the subscription goes with its node)."""
        if self._serialized.buffer:
            self._rcutils.rcutils_uint8_array_fini(ctypes.byref(self._serialized))

    # ------------------------------------------------------------------------ Waitable
    def __enter__(self) -> None:
        self.subscription.handle.__enter__()

    def __exit__(self, t, v, tb) -> None:
        self.subscription.handle.__exit__(t, v, tb)

    def get_num_entities(self) -> NumberOfEntities:
        return NumberOfEntities(num_subs=1)

    def add_to_wait_set(self, wait_set) -> None:
        self._index = wait_set.add_subscription(self.subscription.handle)

    def is_ready(self, wait_set) -> bool:
        if self._index is not None and wait_set.is_ready("subscription", self._index):
            self._ready = True
        return self._ready

    def take_data(self):
        self._ready = False
        return self.take()

    async def execute(self, taken_data) -> None:
        if taken_data is not None:
            self._callback(*taken_data)


def gid_hex(gid: bytes | list[int]) -> str:
    """A GID as hex (the graph's endpoint_gid is a list of ints, the message info's bytes)."""
    return bytes(gid).hex()

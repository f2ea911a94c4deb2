"""How a subscription's callback is called with a taken message, as rclpy calls it (shell code): with the
message alone, or with the message and its message info when the callback cannot be called with the
message alone. Shared by LeanExecutor (messages it waited for) and GraphNode.poll (messages taken at the
node's own time)."""

from __future__ import annotations

import inspect

_WITH_INFO = {}  # callback -> it takes (message, message info)


def takes_message_info(callback) -> bool:
    """True if a subscription callback takes (message, message info), as rclpy decides it: it cannot be
    called with the message alone."""
    try:
        inspect.signature(callback).bind(object())
        return False
    except TypeError:
        return True


def call_with_taken(subscription, taken) -> None:
    """Call the subscription's callback with ``taken``, the (message, info) pair of rcl's take."""
    callback = subscription.callback
    with_info = _WITH_INFO.get(callback)
    if with_info is None:
        with_info = _WITH_INFO[callback] = takes_message_info(callback)
    if with_info:
        callback(*taken)
    else:
        callback(taken[0])

"""LeanExecutor: a single-threaded rclpy executor with less Python work per wake-up (shell code).

rclpy's SingleThreadedExecutor, on every wake-up, gathers each node's entities through callback-group
checks, enters every handle in a contextlib.ExitStack, builds a new wait set, and runs each ready
callback as a Task through a coroutine. On the graph's nodes (about 500 wake-ups a second each) that
machinery costs more than the callbacks themselves (py-spy: 25-75 % of a node's samples in
Executor._wait_for_ready_callbacks). This executor keeps one wait set (rebuilt only when the number of
entities changes), re-adds the entities, waits, and calls the ready callbacks directly, in rclpy's order
(timers, then subscriptions, then services, node by node).

Scope: what the project's nodes use: subscriptions (message only, or message and message info),
timers (any clock; rcl wakes the wait set on a ROS-time jump), services (parameter services), guard
conditions, and ``spin_until_future_complete`` / ``spin_once`` / ``spin``. Callbacks run plainly (a
coroutine callback is not awaited) and in one thread (callback groups are not consulted). A node with
clients or waitables (QoS event handlers, actions) makes a wake-up fall back to SingleThreadedExecutor's
own path, so nothing is silently dropped. A GraphNode's polled subscriptions (``polled_subscriptions``)
are left out of the wait set: the node takes their messages itself (GraphNode.poll). An exception in a
callback propagates out of spin, as with SingleThreadedExecutor.

It uses rclpy's implementation module (rclpy.impl.implementation_singleton: WaitSet) and the entities'
handles as rclpy's own executors do; written against the pinned rclpy (requirements.txt) and checked by
tests/test_lean_executor.py.
"""

from __future__ import annotations

from rclpy.executors import SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as rclpy_impl
from rclpy.utilities import timeout_sec_to_nsec

from uvms_ros_common.subscription_calls import call_with_taken


class LeanExecutor(SingleThreadedExecutor):
    """SingleThreadedExecutor with a cheaper wait-and-dispatch step (module docstring)."""

    def __init__(self, *, context=None):
        super().__init__(context=context)
        self._lean_wait_set = None
        self._lean_counts = None
        self.fallbacks = 0  # wake-ups handed to SingleThreadedExecutor (clients or waitables present)

    # ------------------------------------------------------------------ spinning
    def spin_until_future_complete(self, future, timeout_sec=None):
        if timeout_sec is not None and timeout_sec >= 0:
            return super().spin_until_future_complete(future, timeout_sec)
        future.add_done_callback(lambda _: self.wake())
        while self._context.ok() and not future.done() and not future.cancelled() and not self._is_shutdown:
            self._lean_spin_once(None)
        return None

    def spin_once(self, timeout_sec=None):
        self._lean_spin_once(timeout_sec)

    def spin_once_until_future_complete(self, future, timeout_sec=None):
        # rclpy's spin_until_future_complete with a timeout passes what is left of it as a TimeoutObject
        timeout_sec = getattr(timeout_sec, "timeout", timeout_sec)
        future.add_done_callback(lambda _: self.wake())
        if not future.done():
            self._lean_spin_once(timeout_sec)

    # ------------------------------------------------------------------ one wake-up
    def _lean_spin_once(self, timeout_sec):
        nodes = self.get_nodes()
        subs, timers, services, guards = [], [], [], []
        for node in nodes:
            if next(iter(node.clients), None) is not None or next(iter(node.waitables), None) is not None:
                self.fallbacks += 1
                SingleThreadedExecutor._spin_once_impl(self, timeout_sec)
                return
            polled = getattr(node, "polled_subscriptions", ())  # GraphNode's: taken by the node (poll)
            subs.extend(s for s in node.subscriptions if s not in polled)
            timers.extend(node.timers)
            services.extend(node.services)
            guards.extend(node.guards)
        own_guards = [g for g in (self._guard, self._sigint_gc) if g is not None]
        counts = (len(subs), len(guards) + len(own_guards), len(timers), 0, len(services), 0)
        if counts != self._lean_counts:
            self._lean_wait_set = rclpy_impl.WaitSet(*counts, self._context.handle)
            self._lean_counts = counts
        ws = self._lean_wait_set
        ws.clear_entities()
        for s in subs:
            ws.add_subscription(s.handle)
        for t in timers:
            ws.add_timer(t.handle)
        for s in services:
            ws.add_service(s.handle)
        for g in guards:
            ws.add_guard_condition(g.handle)
        for g in own_guards:
            ws.add_guard_condition(g.handle)
        ws.wait(timeout_sec_to_nsec(timeout_sec))
        if self._is_shutdown or not self._context.ok():
            return
        ready_timers = ws.get_ready_entities("timer")
        ready_subs = ws.get_ready_entities("subscription")
        ready_services = ws.get_ready_entities("service")
        ready_guards = ws.get_ready_entities("guard_condition")
        for t in timers:
            if t.handle.pointer in ready_timers and t.handle.is_timer_ready():
                t.handle.call_timer()
                t.callback()
        for s in subs:
            if s.handle.pointer in ready_subs:
                taken = s.handle.take_message(s.msg_type, s.raw)
                if taken is not None:
                    call_with_taken(s, taken)
        for srv in services:
            if srv.handle.pointer in ready_services:
                request, header = srv.handle.service_take_request(srv.srv_type.Request)
                if header is not None:
                    srv.send_response(srv.callback(request, srv.srv_type.Response()), header)
        for g in guards:
            if g.handle.pointer in ready_guards and g.callback is not None:
                g.callback()

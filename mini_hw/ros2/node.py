"""A ROS 2 node over one Zenoh session, as rmw_zenoh_cpp puts it on the wire.

``Node(session, name, namespace, domain)`` declares the node's liveliness token (``NN``); its
publishers (``MP``), subscriptions (``MS``), services (``SS``) and clients (``SC``,
:mod:`mini_hw.ros2.service`) each declare theirs and are undeclared on ``close()`` (the node's
``close()`` closes them all, then its own token). The session is the caller's (open it with
:mod:`mini_hw.zenoh_session`, with the robot's secret): the node never closes it.

- :meth:`Node.create_publisher` -> :class:`Publisher`: ``publish(msg)`` puts the CDR on the topic's
  key with the attachment (sequence number from 1, source timestamp, the publisher's GID).
  ``has_subscribers`` / ``subscriber_count`` count the matching ``MS`` tokens (any session, any QoS,
  same type and hash), so a camera topic can be published only while someone subscribes;
  ``on_subscribers(count)`` is called on each change.
- :meth:`Node.create_subscription` -> :class:`Subscription`: each sample's attachment and CDR are
  checked, then ``callback(msg)`` runs on the subscription's own thread, from a queue of the QoS's
  depth (keep last: the oldest sample is dropped when the callback falls behind), so a slow
  callback never blocks Zenoh. A bad sample is dropped with one log line.

QoS: reliability and history map to Zenoh's reliability and congestion control as in rmw_zenoh
(``KEEP_ALL`` + ``RELIABLE`` blocks, anything else drops). ``TRANSIENT_LOCAL`` is rmw_zenoh's:
the publisher is Zenoh's advanced publisher with a cache of ``depth`` samples and publisher
detection, the subscription an advanced subscriber that queries late-found publishers' caches.

A ``bulk`` publisher (large, high-rate messages: the camera's images) sends at Zenoh's
``DATA_LOW`` priority, every other one at ``DATA`` (rmw_zenoh's). Each priority has its own
transmission queue, so a congested image stream (a slow subscriber, a starved CPU) fills only its
own: a small message behind it is never dropped for it (head-of-line blocking). This is the remedy
of the ROSCon 2025 rmw_zenoh workshop, which does it in the router's config; here the node does it,
and any rmw_zenoh subscriber receives either priority. Measured with a subscriber that takes 0.2 s
a 2.7 MB image (``benchmarks/bench_ros2_priority.py``): 6 of 1,200 small messages dropped at one
priority, 0 of 1,200 with the images at ``DATA_LOW`` (``docs/ros2_wire.md``).
"""

from __future__ import annotations

import collections
import logging
import threading
from collections.abc import Callable
from typing import Any

import zenoh
import zenoh.ext

from mini_hw.clock import unix_time_ns
from mini_hw.ros2.attachment import Attachment, AttachmentError, gid_of
from mini_hw.ros2.graph import BadInput, Matches, next_id
from mini_hw.ros2.names import (
    DEFAULT,
    RMW_ZENOH_DEFAULT,
    Durability,
    EntityKind,
    History,
    NameError_,
    QoS,
    Reliability,
    Token,
    check_domain,
    check_namespace,
    check_node_name,
    entity_pattern,
    resolve_name,
    topic_key,
)
from mini_hw.ros2.typesupport import Interfaces, MessageType, TypeSupportError, shipped
from mini_hw.zenoh_session.session import priority

log = logging.getLogger("mini.ros2")
HEARTBEAT_S = 0.5
"""A reliable transient-local publisher's sporadic heartbeat (rmw_zenoh's sample-miss detection period)."""
MAX_QUEUE = 10_000
"""The most samples a subscription queues (``KEEP_ALL``, or a larger depth)."""


class Entity:
    """What every entity of a node has: its token, GID and data key; ``close()`` undeclares it."""

    def __init__(self, node: Node, kind: EntityKind, name: str, type_name: str, type_hash: str, qos: QoS) -> None:
        self.node = node
        self.name = name
        self.key = topic_key(node.domain, name, type_name, type_hash)
        self.token = Token(
            domain=node.domain, session_id=node.session_id, node_id=node.node_id,
            entity_id=next_id(node.session_id), kind=kind, namespace=node.namespace, node=node.name,
            enclave=node.enclave, name=name, type_name=type_name, type_hash=type_hash, qos=qos,
        )  # fmt: skip
        self.gid = gid_of(self.token.key())
        self.bad = BadInput(f"{kind.name.lower()} {name}")
        self._declared: list[Any] = []
        self.closed = False

    def _declare_token(self) -> None:
        self._declared.append(self.node.session.liveliness().declare_token(self.token.key()))

    def close(self) -> None:
        """Undeclare the token first (peers see the entity go), then the Zenoh entities."""
        if self.closed:
            return
        self.closed = True
        for declared in reversed(self._declared):
            try:
                declared.undeclare()
            except zenoh.ZError as exc:  # the session is already closed
                log.debug("%s: undeclare: %s", self.name, exc)
        self._declared.clear()
        self.node._forget(self)


class Publisher(Entity):
    """A topic publisher (see the module docstring)."""

    def __init__(self, node: Node, topic: str, msgtype: MessageType, qos: QoS,
                 on_subscribers: Callable[[int], None] | None, bulk: bool = False) -> None:  # fmt: skip
        super().__init__(node, EntityKind.PUBLISHER, topic, msgtype.dds_name, msgtype.type_hash, qos)
        self.type = msgtype
        self.qos = qos
        self.priority = priority(bulk)
        """Zenoh's transmission priority of the samples (the module docstring: ``bulk``)."""
        self._sequence = 0
        self._lock = threading.Lock()
        block = qos.history == History.KEEP_ALL and qos.reliability == Reliability.RELIABLE
        options: dict[str, Any] = {
            "priority": self.priority,
            "congestion_control": zenoh.CongestionControl.BLOCK if block else zenoh.CongestionControl.DROP,
            "reliability": (zenoh.Reliability.BEST_EFFORT if qos.reliability == Reliability.BEST_EFFORT
                            else zenoh.Reliability.RELIABLE),
        }  # fmt: skip
        self._publisher: Any
        if qos.durability == Durability.TRANSIENT_LOCAL:
            # rmw_zenoh: an advanced publisher keeping the last `depth` samples for late joiners,
            # detectable by them, with sporadic heartbeats when reliable (last-sample miss detection)
            miss = (zenoh.ext.MissDetectionConfig(heartbeat=None, sporadic_heartbeat=HEARTBEAT_S)
                    if qos.reliability != Reliability.BEST_EFFORT else None)  # fmt: skip
            self._publisher = zenoh.ext.declare_advanced_publisher(
                node.session, self.key, cache=zenoh.ext.CacheConfig(max_samples=_depth(qos)),
                publisher_detection=True, sample_miss_detection=miss, **options,
            )  # fmt: skip
        else:
            self._publisher = node.session.declare_publisher(self.key, **options)
        self._declared.append(self._publisher)
        pattern = entity_pattern(node.domain, EntityKind.SUBSCRIPTION, topic, msgtype.dds_name, msgtype.type_hash)
        self.subscribers = Matches(node.session, pattern, on_subscribers)
        self._declared.append(self.subscribers)
        self._declare_token()

    @property
    def has_subscribers(self) -> bool:
        return self.subscribers.count > 0

    @property
    def subscriber_count(self) -> int:
        return self.subscribers.count

    def wait_for_subscribers(self, timeout: float) -> bool:
        return self.subscribers.wait(timeout)

    def publish(self, message: Any) -> None:
        """Serialise ``message`` (a :meth:`MessageType.make` result) and put it on the topic."""
        self.publish_cdr(self.type.serialize(message))

    def publish_cdr(self, cdr: bytes | bytearray) -> None:
        """Put already-serialised CDR on the topic, with the next attachment. Once the publisher is
        closed (the node stopping while a producer thread still publishes) the sample is dropped."""
        with self._lock:
            if self.closed:
                log.debug("publisher %s is closed: sample dropped", self.name)
                return
            self._sequence += 1
            attachment = Attachment(self._sequence, self.node.stamp_ns(), self.gid).encode()
            self._publisher.put(cdr, attachment=attachment)

    def close(self) -> None:
        with self._lock:  # no put between the undeclaration and the end of close
            super().close()


class Subscription(Entity):
    """A topic subscription (see the module docstring)."""

    def __init__(self, node: Node, topic: str, msgtype: MessageType, callback: Callable[[Any], None], qos: QoS) -> None:
        super().__init__(node, EntityKind.SUBSCRIPTION, topic, msgtype.dds_name, msgtype.type_hash, qos)
        self.type = msgtype
        self.callback = callback
        self.received = 0
        """Samples handed to the callback."""
        self.dropped = 0
        """Good samples dropped because the callback fell ``depth`` samples behind."""
        depth = MAX_QUEUE if qos.history == History.KEEP_ALL else max(1, min(qos.depth, MAX_QUEUE))
        self._queue: collections.deque[tuple[Any, Attachment]] = collections.deque(maxlen=depth)
        self._ready = threading.Condition()
        self._thread = threading.Thread(target=self._run, name=f"ros2-sub {topic}", daemon=True)
        self._thread.start()
        if qos.durability == Durability.TRANSIENT_LOCAL:  # rmw_zenoh: ask late-found publishers for their cache
            history = zenoh.ext.HistoryConfig(detect_late_publishers=True, max_samples=_depth(qos))
            self._declared.append(zenoh.ext.declare_advanced_subscriber(
                node.session, self.key, self._on_sample, history=history, subscriber_detection=True))  # fmt: skip
        else:
            self._declared.append(node.session.declare_subscriber(self.key, self._on_sample))
        pattern = entity_pattern(node.domain, EntityKind.PUBLISHER, topic, msgtype.dds_name, msgtype.type_hash)
        self.publishers = Matches(node.session, pattern)
        self._declared.append(self.publishers)
        self._declare_token()

    @property
    def publisher_count(self) -> int:
        return self.publishers.count

    def wait_for_publishers(self, timeout: float) -> bool:
        return self.publishers.wait(timeout)

    def _on_sample(self, sample: zenoh.Sample) -> None:
        try:
            attachment = Attachment.parse(None if sample.attachment is None else sample.attachment.to_bytes())
            message = self.type.deserialize(sample.payload.to_bytes())
        except (AttachmentError, TypeSupportError) as exc:
            self.bad.report(exc)
            return
        with self._ready:
            if len(self._queue) == self._queue.maxlen:
                self.dropped += 1
            self._queue.append((message, attachment))
            self._ready.notify()

    def _run(self) -> None:
        while True:
            with self._ready:
                self._ready.wait_for(lambda: self._queue or self.closed)
                if not self._queue:
                    return
                message, _ = self._queue.popleft()
            try:
                self.callback(message)
            except Exception as exc:  # noqa: BLE001 - one failing callback must not end the subscription
                log.error("subscription %s: the callback failed: %s: %s", self.name, type(exc).__name__, exc)
                log.debug("the callback's traceback", exc_info=True)
            self.received += 1

    def close(self) -> None:
        super().close()
        with self._ready:
            self._queue.clear()
            self._ready.notify_all()
        if self._thread is not threading.current_thread():
            self._thread.join(timeout=5.0)


class Node:
    """A ROS 2 node on ``session`` (see the module docstring)."""

    def __init__(
        self, session: zenoh.Session, name: str, namespace: str = "/", domain: int = 0, *,
        interfaces: Interfaces | None = None, enclave: str = "/", stamp_ns: Callable[[], int] = unix_time_ns,
    ) -> None:  # fmt: skip
        self.session = session
        self.name = check_node_name(name)
        self.namespace = check_namespace(namespace)
        self.enclave = enclave if enclave == "/" else check_namespace(enclave)
        self.domain = check_domain(domain)
        self.interfaces = interfaces if interfaces is not None else shipped()
        self.stamp_ns = stamp_ns
        """The wall clock of the node's stamps (ns since the epoch); injected in tests."""
        self.session_id = str(session.info.zid())
        self.node_id = next_id(self.session_id)
        self.token = Token(domain=self.domain, session_id=self.session_id, node_id=self.node_id,
                           entity_id=self.node_id, kind=EntityKind.NODE, namespace=self.namespace,
                           node=self.name, enclave=self.enclave)  # fmt: skip
        self.entities: list[Entity] = []
        self._lock = threading.Lock()
        self._token: Any = session.liveliness().declare_token(self.token.key())

    def resolve(self, name: str, what: str = "topic") -> str:
        """The fully qualified name of ``name`` for this node (``chatter``, ``/chatter``, ``~/x``)."""
        return resolve_name(name, self.namespace, self.name, what)

    def stamp(self) -> dict[str, int]:
        """Now as a ``builtin_interfaces/Time`` (``{"sec", "nanosec"}``) for a message header."""
        sec, nanosec = divmod(self.stamp_ns(), 1_000_000_000)
        return {"sec": sec, "nanosec": nanosec}

    def create_publisher(self, topic: str, msgtype: str, qos: QoS = DEFAULT, *,
                         on_subscribers: Callable[[int], None] | None = None, bulk: bool = False) -> Publisher:
        """A publisher of ``msgtype`` on ``topic``; ``bulk`` for large, high-rate messages (images):
        sent at a lower Zenoh priority, so they never hold up the node's small ones (the module
        docstring)."""
        _check_qos(qos)
        message = self.interfaces.message(msgtype)
        return self._add(Publisher(self, self.resolve(topic), message, qos, on_subscribers, bulk))

    def create_subscription(self, topic: str, msgtype: str, callback: Callable[[Any], None],
                            qos: QoS = DEFAULT) -> Subscription:  # fmt: skip
        _check_qos(qos)
        return self._add(Subscription(self, self.resolve(topic), self.interfaces.message(msgtype), callback, qos))

    def create_service(self, name: str, srvtype: str, handler: Callable[[Any], Any]) -> Any:
        """A service server (:class:`mini_hw.ros2.service.Service`): ``handler(request) -> response``."""
        from mini_hw.ros2.service import Service

        return self._add(Service(self, self.resolve(name, "service"), self.interfaces.service(srvtype), handler))

    def create_client(self, name: str, srvtype: str) -> Any:
        """A service client (:class:`mini_hw.ros2.service.Client`): ``call(request, timeout)``."""
        from mini_hw.ros2.service import Client

        return self._add(Client(self, self.resolve(name, "service"), self.interfaces.service(srvtype)))

    def _add(self, entity: Any) -> Any:
        with self._lock:
            self.entities.append(entity)
        return entity

    def _forget(self, entity: Entity) -> None:
        with self._lock:
            if entity in self.entities:
                self.entities.remove(entity)

    def close(self) -> None:
        """Close every entity, then undeclare the node's token. Idempotent."""
        with self._lock:
            entities = list(self.entities)
        for entity in reversed(entities):
            entity.close()
        if self._token is not None:
            try:
                self._token.undeclare()
            except zenoh.ZError as exc:
                log.debug("node %s: undeclare: %s", self.name, exc)
            self._token = None

    def __enter__(self) -> Node:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _check_qos(qos: QoS) -> None:
    if not isinstance(qos, QoS):
        raise NameError_(f"qos must be a mini_hw.ros2.names.QoS, got {qos!r}")


def _depth(qos: QoS) -> int:
    """Samples a transient-local cache keeps: the depth, or rmw_zenoh's 42 for 0 or KEEP_ALL."""
    return qos.depth if qos.history != History.KEEP_ALL and qos.depth > 0 else RMW_ZENOH_DEFAULT.depth

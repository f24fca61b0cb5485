"""The node API against an independent implementation: zenoh-ros2-sdk, in its own process, connected
in client mode to our listener with the secret; and raw Zenoh sessions decoding what we put on the
wire with rosbags and the SDK's parsers."""

from __future__ import annotations

import json
import logging
import threading
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

pytest.importorskip("rosbags", reason="the ROS 2 wire layer needs the [ros2] extra: pip install 'mini-hw[ros2]'")
pytest.importorskip("zenoh_ros2_sdk", reason="the test peer: pip install zenoh-ros2-sdk")

import zenoh  # noqa: E402
from rosbags.typesys import Stores, get_types_from_msg, get_typestore  # noqa: E402
from zenoh_ros2_sdk.attachment import Attachment as SdkAttachment  # noqa: E402

from mini_hw.ros2.attachment import Attachment  # noqa: E402
from mini_hw.ros2.names import (  # noqa: E402
    SENSOR_DATA,
    Durability,
    EntityKind,
    History,
    QoS,
    Token,
    parse_topic_key,
)
from mini_hw.ros2.node import Node  # noqa: E402
from mini_hw.ros2.service import ServiceError  # noqa: E402
from mini_hw.zenoh_session.secret import new_secret  # noqa: E402
from tests.drivers.zenoh.served import eventually  # noqa: E402
from tests.ros2.peers import WAIT_S, Listener, Peer  # noqa: E402
from tests.ros2.test_names import GRAMMAR  # noqa: E402

JAZZY = get_typestore(Stores.ROS2_JAZZY)


@pytest.fixture(scope="module")
def listener() -> Iterator[Listener]:
    ours = Listener()
    try:
        yield ours
    finally:
        ours.close()


@pytest.fixture
def node(listener: Listener, request: pytest.FixtureRequest) -> Iterator[Node]:
    with Node(listener.session, request.node.name.split("[")[0][:60], "/") as ours:
        yield ours


def _routed(publisher: Any) -> bool:
    """Zenoh routes the topic to the subscriber: the SDK's graph token (``has_subscribers``) can reach
    us before its subscriber's own declaration, and a volatile sample put in between reaches nobody
    (on a loaded machine the peer then waited 60 s for a message that was never delivered)."""
    return bool(publisher._publisher.matching_status.matching)


def test_the_sdks_subscriber_decodes_our_joint_states_and_we_see_it_subscribe(listener: Listener, node: Node) -> None:
    publisher = node.create_publisher("/joint_states", "sensor_msgs/msg/JointState")
    seen: list[int] = []
    publisher.subscribers.on_change = seen.append
    assert not publisher.has_subscribers
    peer = Peer(listener, "subscribe", "/joint_states", "sensor_msgs/msg/JointState", "3")
    try:
        peer.expect("ready")
        assert publisher.wait_for_subscribers(WAIT_S), peer.tail()  # its MS token, seen through liveliness
        assert eventually(lambda: _routed(publisher), WAIT_S), peer.tail()
        (token,) = publisher.subscribers.tokens()
        assert token.kind is EntityKind.SUBSCRIPTION and token.node == "sdk_listener"
        for i in range(3):
            publisher.publish(publisher.type.make(
                header={"stamp": {"sec": 10 + i, "nanosec": 5}, "frame_id": "base_link"},
                name=["head_pan", "head_tilt"], position=[0.25 * i, -0.5], velocity=[0.0, 0.0], effort=[],
            ))  # fmt: skip
            msg = peer.expect("msg")
            assert msg["header"] == {"stamp": {"sec": 10 + i, "nanosec": 5}, "frame_id": "base_link"}
            assert msg["name"] == ["head_pan", "head_tilt"] and msg["position"] == [0.25 * i, -0.5]
        assert peer.close() == 0
    finally:
        peer.close()
    assert eventually(lambda: not publisher.has_subscribers, WAIT_S), "the peer's token should go with it"
    assert seen[0] == 1 and seen[-1] == 0


def test_transient_local_late_joiners_get_the_cache_the_sdks_and_ours(listener: Listener, node: Node) -> None:
    """rmw_zenoh's TRANSIENT_LOCAL: published before anyone subscribes, received by a late
    subscriber: the SDK's (which queries the advanced publisher's cache itself) and ours (Zenoh's
    advanced subscriber: every cached sample, with its attachment)."""
    latched = QoS(durability=Durability.TRANSIENT_LOCAL, depth=5)
    publisher = node.create_publisher("/latched", "std_msgs/msg/String", latched)
    assert publisher.token.key().endswith("/:1:,5:,:,:,,")
    for text in ("first", "second"):
        publisher.publish(publisher.type.make(data=text))
    # the SDK's cache query keeps Zenoh's default consolidation (the latest sample per key): it gets one
    peer = Peer(listener, "subscribe", "/latched", "std_msgs/msg/String", "1", latched.token())
    try:
        assert peer.expect("msg")["data"] == "second"
    finally:
        assert peer.close() == 0
    got: list[str] = []
    both = threading.Event()
    with listener.client() as other, Node(other, "late") as late:
        late.create_subscription("/latched", "std_msgs/msg/String",
                                 lambda m: (got.append(m.data), len(got) == 2 and both.set()), latched)  # fmt: skip
        assert both.wait(WAIT_S)
    assert got == ["first", "second"]


def test_our_subscription_receives_the_sdks_publisher(listener: Listener, node: Node) -> None:
    got: list[Any] = []
    arrived = threading.Event()
    subscription = node.create_subscription("/say", "std_msgs/msg/String", lambda m: (got.append(m), arrived.set()))
    peer = Peer(listener, "publish", "/say", "std_msgs/msg/String", json.dumps({"data": "bonjour"}))
    try:
        peer.expect("ready")
        assert arrived.wait(WAIT_S), peer.tail()
        assert got[0].data == "bonjour"
        assert subscription.wait_for_publishers(WAIT_S) and subscription.publisher_count == 1
    finally:
        assert peer.close() == 0
    assert subscription.bad.count == 0


def test_the_sdks_client_calls_our_service(listener: Listener, node: Node) -> None:
    calls: list[Any] = []

    def handler(request: Any) -> Any:
        calls.append(request)
        return service.type.response.make(success=request.data, message=f"torque {'on' if request.data else 'off'}")

    service = node.create_service("/servos/enable", "std_srvs/srv/SetBool", handler)
    peer = Peer(listener, "call", "/servos/enable", "std_srvs/srv/SetBool", json.dumps({"data": True}))
    try:
        assert peer.expect("response") == {"success": True, "message": "torque on"}
    finally:
        assert peer.close() == 0
    assert [c.data for c in calls] == [True] and service.served == 1


def test_our_service_reply_echoes_the_requests_sequence_number_and_gid(listener: Listener, node: Node) -> None:
    """A raw client: the request's attachment built by the SDK's code, the reply's parsed by it."""
    service = node.create_service("/rest", "std_srvs/srv/Trigger", lambda r: service.type.response.make(success=True))
    client_gid = bytes(range(16))
    with listener.client() as raw:
        assert eventually(lambda: any(r.ok for r in raw.liveliness().get(service.token.key(), timeout=1.0)), WAIT_S)
        cdr = service.type.request.serialize(service.type.request.make())
        replies = list(raw.get(service.key, target=zenoh.QueryTarget.ALL_COMPLETE, payload=cdr,
                               attachment=SdkAttachment(41, 123, client_gid).to_bytes(), timeout=WAIT_S))  # fmt: skip
    (reply,) = replies
    assert reply.ok is not None, reply.err
    echoed = SdkAttachment.from_bytes(reply.ok.attachment.to_bytes())
    assert (echoed.sequence_id, echoed.gid) == (41, client_gid) and echoed.timestamp_ns > 123
    # rosbags bundles no services: its parse of the Jazzy response text decodes ours
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg("bool success\nstring message", "std_srvs/msg/Trigger_Response"))
    assert store.deserialize_cdr(reply.ok.payload.to_bytes(), "std_srvs/msg/Trigger_Response").success is True


def test_our_client_calls_the_sdks_server(listener: Listener, node: Node) -> None:
    # SetBool, not Trigger: the SDK cannot load a service whose request is empty
    client = node.create_client("/sdk/enable", "std_srvs/srv/SetBool")
    answer = json.dumps({"success": True, "message": "ok"})
    peer = Peer(listener, "serve", "/sdk/enable", "std_srvs/srv/SetBool", answer)
    try:
        peer.expect("ready")
        assert client.wait_for_service(WAIT_S), peer.tail()
        response = None
        for _ in range(20):  # the SDK declares its token before its queryable: a first call may find none
            try:
                response = client.call(client.type.request.make(data=True), timeout=WAIT_S)
                break
            except ServiceError as exc:
                assert "no service server answered" in str(exc)
                threading.Event().wait(0.1)
        assert response is not None
        assert (response.success, response.message) == (True, "ok")
        assert peer.expect("request") == {"data": True}
    finally:
        assert peer.close() == 0


def test_what_we_publish_is_rmw_zenohs_wire_format_and_rosbags_decodes_it(listener: Listener, node: Node) -> None:
    """A raw subscriber: the key is design.md's, the attachment parses (SDK and ours), rosbags'
    own Jazzy definitions decode the CDR; camera-sized images too."""
    samples: list[zenoh.Sample] = []
    arrived = threading.Event()
    image = node.create_publisher("/camera/color/image_raw", "sensor_msgs/msg/Image", SENSOR_DATA)
    with listener.client() as raw:
        sub = raw.declare_subscriber("0/camera/**", lambda s: (samples.append(s), arrived.set()))
        frame = np.arange(480 * 640 * 3, dtype=np.uint32).astype(np.uint8).reshape(480, 640, 3)  # as OpenCV's
        pixels = frame.tobytes()
        msg = image.type.make(header={"frame_id": "camera_color"}, height=480, width=640, encoding="bgr8",
                              step=640 * 3, data=frame)  # fmt: skip
        assert eventually(lambda: (image.publish(msg), arrived.wait(0.2))[1], WAIT_S)
        sub.undeclare()
    sample = samples[0]
    assert str(sample.key_expr) == image.key
    assert parse_topic_key(image.key) == (0, "/camera/color/image_raw", "sensor_msgs::msg::dds_::Image_",
                                          JAZZY.hash_rihs01("sensor_msgs/msg/Image"))  # fmt: skip
    theirs = SdkAttachment.from_bytes(sample.attachment.to_bytes())
    ours = Attachment.parse(sample.attachment.to_bytes())
    assert theirs.gid == ours.gid == image.gid and theirs.sequence_id == ours.sequence_number >= 1
    decoded = JAZZY.deserialize_cdr(sample.payload.to_bytes(), "sensor_msgs/msg/Image")
    assert (decoded.width, decoded.height, decoded.encoding, decoded.header.frame_id) == (640, 480, "bgr8",
                                                                                           "camera_color")
    assert decoded.data.tobytes() == pixels


def test_a_buffer_overwritten_after_publish_cdr_does_not_change_what_was_sent(listener: Listener, node: Node) -> None:
    """mini_hw/ros2/cdr.py's writers reuse one buffer from message to message: Zenoh must have copied
    the payload before ``put`` returns (as zenoh-python 1.x's ``ZBytes`` does for a bytearray)."""
    from mini_hw.ros2.cdr import ImageCdr

    received: list[bytes] = []
    arrived = threading.Event()
    # reliable, keep all: Zenoh blocks rather than drops, so each sample arrives on a loaded machine too
    publisher = node.create_publisher("/camera/color/image_raw", "sensor_msgs/msg/Image", QoS(history=History.KEEP_ALL))
    writer = ImageCdr()
    frames = [np.full((120, 160, 3), value, dtype=np.uint8) for value in (1, 2, 3)]
    garbage = np.full((120, 160, 3), 255, dtype=np.uint8)
    with listener.client() as raw:
        sub = raw.declare_subscriber(publisher.key, lambda s: (received.append(s.payload.to_bytes()), arrived.set()))
        assert eventually(lambda: _routed(publisher), WAIT_S)
        sent = []
        for stamp, frame in enumerate(frames):
            cdr = writer.write(stamp, 0, "f", 120, 160, "bgr8", 480, frame)
            sent.append(bytes(cdr))
            publisher.publish_cdr(cdr)
            writer.write(99, 0, "f", 120, 160, "bgr8", 480, garbage)  # the same buffer, overwritten at once
            assert eventually(lambda n=stamp + 1: len(received) >= n, WAIT_S)
        sub.undeclare()
    assert received == sent
    assert [JAZZY.deserialize_cdr(r, "sensor_msgs/msg/Image").data[0] for r in received] == [1, 2, 3]


def test_the_sdk_lists_our_topics_and_services_and_our_tokens_follow_the_grammar(listener: Listener) -> None:
    with Node(listener.session, "mini", "/robot") as node:
        node.create_publisher("joint_states", "sensor_msgs/msg/JointState")
        node.create_subscription("~/say", "std_msgs/msg/String", lambda m: None)
        node.create_service("dms/rest", "std_srvs/srv/Trigger", lambda r: None)
        peer = Peer(listener, "list")
        try:
            listing = peer.expect("listing")
        finally:
            peer.close()
        with listener.client() as raw:
            keys = [str(r.ok.key_expr) for r in raw.liveliness().get("@ros2_lv/0/**", timeout=2.0) if r.ok]
    topics, services = dict(listing["topics"]), dict(listing["services"])
    assert topics["/robot/joint_states"] == ["sensor_msgs/msg/JointState"]
    assert topics["/robot/mini/say"] == ["std_msgs/msg/String"]
    assert services["/robot/dms/rest"] == ["std_srvs/srv/Trigger"]
    ours = [k for k in keys if f"/{node.session_id}/" in k and "/mini" in k]
    assert len(ours) == 4  # the node and its three entities
    for key in ours:
        assert GRAMMAR.fullmatch(key), key
        assert Token.parse(key).namespace == "/robot"


def test_closing_undeclares_every_token(listener: Listener) -> None:
    node = Node(listener.session, "short_lived", "/")
    publisher = node.create_publisher("/a", "std_msgs/msg/Bool")
    node.create_service("/b", "std_srvs/srv/Empty", lambda r: None)
    with listener.client() as raw:

        def mine() -> list[str]:
            return [str(r.ok.key_expr) for r in raw.liveliness().get("@ros2_lv/0/**", timeout=1.0)
                    if r.ok and "/short_lived" in str(r.ok.key_expr)]  # fmt: skip

        assert eventually(lambda: len(mine()) == 3, WAIT_S)
        node.close()
        assert eventually(lambda: mine() == [], WAIT_S)
    node.close()  # idempotent
    publisher.publish(publisher.type.make())  # a producer thread late at shutdown: dropped, no error


def test_bad_samples_and_requests_are_one_log_line_and_the_entity_goes_on(
    listener: Listener, node: Node, caplog: pytest.LogCaptureFixture
) -> None:
    got: list[Any] = []
    arrived = threading.Event()
    sub = node.create_subscription("/say", "std_msgs/msg/String", lambda m: (got.append(m.data), arrived.set()))
    service = node.create_service("/echo", "std_srvs/srv/SetBool", lambda r: service.type.response.make(success=r.data))
    good = sub.type.serialize(sub.type.make(data="still here"))
    att = Attachment(1, 0, bytes(16)).encode()
    caplog.set_level(logging.WARNING, logger="mini.ros2")
    with listener.client() as raw:
        assert eventually(lambda: any(r.ok for r in raw.liveliness().get(sub.token.key(), timeout=1.0)), WAIT_S)
        raw.put(sub.key, good)  # no attachment
        raw.put(sub.key, good, attachment=b"\x01\x02")  # a short one
        raw.put(sub.key, b"\x00\x01\x00\x00\xff\xff\xff\xff", attachment=att)  # a string of 4 GB
        raw.put(sub.key, good, attachment=att)
        assert arrived.wait(WAIT_S)
        replies = list(raw.get(service.key, target=zenoh.QueryTarget.ALL_COMPLETE, payload=b"junk",
                               attachment=att, timeout=WAIT_S))  # fmt: skip
    assert got == ["still here"] and sub.bad.count == 3
    assert replies[0].err is not None and "bad request" in replies[0].err.payload.to_string()
    lines = [r for r in caplog.records if r.name == "mini.ros2"]
    assert [r.getMessage().split(":")[0] for r in lines] == ["subscription /say", "service /echo"]
    assert all(r.exc_info is None and "\n" not in r.getMessage() for r in lines)


def test_a_peer_without_the_secret_is_refused(listener: Listener, node: Node) -> None:
    """The same user/password handshake as mini serve: no secret or a wrong one, no session."""
    publisher = node.create_publisher("/private", "std_msgs/msg/String")
    for secret in (None, new_secret()):
        with pytest.raises(zenoh.ZError, match="Unable to connect"):
            listener.client(secret=secret)
    peer = Peer(listener, "subscribe", "/private", "std_msgs/msg/String", "1", secret=new_secret())
    assert peer.close() != 0 and not publisher.has_subscribers
    with pytest.raises(ServiceError, match="no service server answered"):
        node.create_client("/nobody", "std_srvs/srv/Trigger").call(
            node.interfaces.service("std_srvs/srv/Trigger").request.make(), timeout=0.5
        )


class _Bytes:
    def __init__(self, data: bytes) -> None:
        self.data = data

    def to_bytes(self) -> bytes:
        return self.data


class _Sample:
    """What a subscription reads of a Zenoh sample: its attachment and payload."""

    def __init__(self, attachment: bytes | None, payload: bytes) -> None:
        self.attachment = None if attachment is None else _Bytes(attachment)
        self.payload = _Bytes(payload)


_good_attachment = Attachment(1, 0, bytes(16)).encode()


@settings(max_examples=150)
@given(st.one_of(st.none(), st.binary(max_size=40), st.just(_good_attachment)),
       st.one_of(st.binary(max_size=64), st.binary(max_size=16).map(lambda b: b"\x00\x01\x00\x00" + b)))  # fmt: skip
def test_no_sample_crashes_a_subscription(listener: Listener, attachment: bytes | None, payload: bytes) -> None:
    """Any attachment and payload: decoded and handed on, or dropped and counted; never an exception."""
    with Node(listener.session, "fuzzed") as node:
        delivered = threading.Event()
        sub = node.create_subscription("/fuzz", "sensor_msgs/msg/JointState", lambda m: delivered.set())
        sub._on_sample(_Sample(attachment, payload))  # type: ignore[arg-type]
        assert sub.bad.count == 1 or delivered.wait(WAIT_S)
        assert not (sub.bad.count and delivered.is_set())


def test_over_tls_the_sdk_with_the_ca_and_the_secret_gets_in_and_plain_tcp_does_not(
    tmp_path_factory: pytest.TempPathFactory,
) -> None:
    """mini serve's TLS, for ROS 2: the robot's certificate, the workstation's Zenoh config with the
    lab's CA (mutual TLS), the secret on top; one without the CA's certificates, or speaking plain tcp,
    gets nothing."""
    from tests.drivers.zenoh import pki

    if pki.OPENSSL is None:
        pytest.skip("the openssl command is needed to make certificates")
    d = tmp_path_factory.mktemp("ros2-pki")
    ca = pki.make_ca(d, "lab-ca")
    robot = pki.tls_config(d / "robot.json5", ca, *pki.make_cert(d, "lab-ca", "robot"))
    workstation = pki.tls_config(d / "workstation.json5", ca, *pki.make_cert(d, "lab-ca", "workstation"))
    tls = Listener("tls", str(robot))
    try:
        with Node(tls.session, "mini_tls") as node:
            publisher = node.create_publisher("/joint_states", "sensor_msgs/msg/JointState")
            peer = Peer(tls, "subscribe", "/joint_states", "sensor_msgs/msg/JointState", "1",
                        zenoh_config=str(workstation))
            try:
                peer.expect("ready")
                assert publisher.wait_for_subscribers(WAIT_S), peer.tail()
                assert eventually(lambda: _routed(publisher), WAIT_S), peer.tail()
                publisher.publish(publisher.type.make(name=["head_pan"], position=[0.5]))
                assert peer.expect("msg")["position"] == [0.5]
            finally:
                assert peer.close() == 0
            assert eventually(lambda: not publisher.has_subscribers, WAIT_S)
            stranger = Peer(tls, "subscribe", "/joint_states", "sensor_msgs/msg/JointState", "1")  # no lab CA
            tls.endpoint = tls.endpoint.replace("tls/", "tcp/")
            plain = Peer(tls, "subscribe", "/joint_states", "sensor_msgs/msg/JointState", "1")
            assert stranger.close() != 0 and plain.close() != 0 and not publisher.has_subscribers
    finally:
        tls.close()

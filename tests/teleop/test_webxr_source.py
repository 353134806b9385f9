"""The WebXR source: its page in a real headless Chromium, its WebSocket, HTTPS, the spec."""

from __future__ import annotations

import json
import logging
import math
import os
import shutil
import ssl
import subprocess
import tempfile
import time
import urllib.error
import urllib.request
from urllib.parse import quote

import numpy as np
import pytest

websockets_client = pytest.importorskip("websockets.sync.client")

from armik.errors import InputError  # noqa: E402
from armik.teleop.sources import source_from_spec  # noqa: E402
from armik.teleop.webxr_source import TlsFiles, WebXrPoseSource  # noqa: E402

S = math.sqrt(0.5)
CHROMIUM = shutil.which("chromium")


def poll_until(source, received, timeout_s=15.0):
    """Poll as the loop does (every millisecond here) until ``received`` messages came in."""
    poses = []
    deadline = time.monotonic() + timeout_s
    while source.stats().received < received and time.monotonic() < deadline:
        pose = source.poll()
        if pose is not None:
            poses.append(pose)
        time.sleep(0.001)
    pose = source.poll()
    if pose is not None:
        poses.append(pose)
    return poses


@pytest.fixture
def source():
    source = WebXrPoseSource(port=0)
    yield source
    source.close()


def ws_url(source, query="space=grip"):
    host, port = source.address
    return f"ws://{host}:{port}/pose?{query}"


def message(t, position, quat=(0, 0, 0, 1), **fields):
    return json.dumps(
        {"t": t, "position": position, "orientation": {"quat_xyzw": list(quat)}, **fields}
    )


@pytest.mark.skipif(CHROMIUM is None, reason="needs Debian's chromium (apt-get install chromium)")
def test_the_page_in_headless_chromium_streams_poses_into_the_body_frame(source, tmp_path):
    # Eight frames as the XR loop would see them: the controller hanging (identity) rising 1 cm a
    # frame, then turned forward, thumb up; frame 4 has a zero quaternion (a tracking glitch),
    # and the pause after it lets a poll read it (newest wins: a newer frame would skip it).
    frames = [
        {"t": 0.03 * k, "position": [0.2, 1.1 + 0.01 * k, -0.4], "quat_xyzw": [0, 0, 0, 1]}
        for k in range(4)
    ]
    frames.append({"t": 0.12, "position": [0.2, 1.1, -0.4], "quat_xyzw": [0, 0, 0, 0]})
    frames += [
        {"t": 0.4 + 0.03 * k, "position": [0.0, 1.0, -0.5], "quat_xyzw": [S, 0, 0, S]}
        for k in range(2)
    ]
    frames.append(
        {"t": 0.49, "position": [0.0, 1.0, -0.5], "quat_xyzw": [S, 0, 0, S], "enabled": False,
         "gripper": 0.5}
    )  # fmt: skip
    url = source.url + "?script=" + quote(json.dumps(frames))
    # Chromium's scratch folders go in a short folder of the test's own (its sockets there
    # need a short path: under tmp_path they fail), removed after.
    scratch = tempfile.mkdtemp(prefix="armik-chromium-")
    browser = subprocess.Popen(
        [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run",
         f"--user-data-dir={tmp_path / 'profile'}", url],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env={**os.environ, "TMPDIR": scratch},
    )  # fmt: skip
    try:
        poses = poll_until(source, len(frames))
    finally:
        browser.terminate()
        browser.wait(timeout=10)
        shutil.rmtree(scratch, ignore_errors=True)
    stats = source.stats()
    assert source.connections == 1
    assert stats.received == 8 and stats.dropped == 1  # the glitch counted, not fatal
    assert stats.superseded + len(poses) + stats.dropped == stats.received
    by_seq = {pose.seq: pose for pose in poses}
    assert 4 not in by_seq and 7 in by_seq  # the page numbers its messages; the last arrived
    for seq, pose in by_seq.items():
        if seq < 4:  # hanging: WebXR (x, y, z) is armik (x, −z, y); the wrist 8 cm up the hand
            assert np.allclose(pose.position_m, [0.2, 0.4, 1.1 + 0.01 * seq + 0.08])
            assert np.allclose(pose.R_body_hand, [[0, 0, 1], [0, 1, 0], [-1, 0, 0]])
        else:  # forward, thumb up: u = +Y, v = +Z, w = +X; the wrist 8 cm behind the fist
            assert np.allclose(pose.position_m, [0.0, 0.5 - 0.08, 1.0])
            assert np.allclose(pose.R_body_hand, [[0, 0, 1], [1, 0, 0], [0, 1, 0]])
    last = by_seq[7]
    assert last.enabled is False and last.gripper == 0.5
    assert last.received_s is not None and last.received_s <= time.monotonic()


def test_the_page_is_served_and_other_paths_are_not_found(source):
    with urllib.request.urlopen(source.url, timeout=5) as reply:
        assert reply.headers["Content-Type"].startswith("text/html")
        assert b'src="armik-webxr.js"' in reply.read()
    with urllib.request.urlopen(source.url + "armik-webxr.js", timeout=5) as reply:
        assert b"poseMessage" in reply.read()
    with pytest.raises(urllib.error.HTTPError) as err:
        urllib.request.urlopen(source.url + "secret.txt", timeout=5)
    assert err.value.code == 404
    err.value.close()


def test_malformed_and_oversized_messages_are_counted_and_the_socket_stays_open(source):
    bad = [
        "not json",
        message(0.0, [0, 1, 0], bogus=[0] * 3000),  # over the 4096-byte bound
        message(0.1, [0, 1, float("nan")]),  # NaN is not JSON
    ]
    poses = []
    with websockets_client.connect(ws_url(source)) as socket:
        for count, text in enumerate(bad, start=1):  # one at a time: newest wins in a poll
            socket.send(text)
            poses += poll_until(source, count, timeout_s=5.0)
        socket.send(message(0.2, [0.1, 1.0, -0.2], quat=(0, 0, 0, 2)))  # normalised, kept
        poses += poll_until(source, 4, timeout_s=5.0)
    assert source.stats().received == 4 and source.stats().dropped == 3
    assert len(poses) == 1 and np.allclose(poses[0].position_m, [0.1, 0.2, 1.08])


def test_a_newer_browser_takes_over_and_the_older_one_is_closed(source, caplog):
    with websockets_client.connect(ws_url(source)) as first:
        first.send(message(0.0, [0.0, 1.0, 0.0]))
        assert len(poll_until(source, 1, timeout_s=5.0)) == 1
        with websockets_client.connect(ws_url(source)) as second:
            with pytest.raises(Exception, match="4001"):
                first.recv(timeout=5)
            second.send(message(0.1, [0.3, 1.0, 0.0]))
            poses = poll_until(source, 2, timeout_s=5.0)
    assert source.connections == 2
    assert len(poses) == 1 and np.allclose(poses[0].position_m, [0.3, 0.0, 1.08])
    # The one documented warning, not "connection handler failed" and a traceback (a review).
    assert not [r for r in caplog.records if r.levelno >= logging.ERROR], caplog.text


def test_a_page_that_reconnects_after_its_socket_closed_is_no_takeover(source, caplog):
    # A review: after a 1009 close the page's reconnect was logged as "another browser
    # connected; it drives now", every time.
    for k in range(2):
        with websockets_client.connect(ws_url(source)) as socket:
            socket.send(message(0.1 * k, [0.0, 1.0, 0.0]))
            assert len(poll_until(source, k + 1, timeout_s=5.0)) == 1
        deadline = time.monotonic() + 5.0
        while source._driver is not None and time.monotonic() < deadline:
            time.sleep(0.01)  # the server sees the close
    assert source.connections == 2
    assert "another browser" not in caplog.text


def test_a_phone_connection_is_read_in_view_space(source):
    with websockets_client.connect(ws_url(source, "space=viewer")) as socket:
        socket.send(message(0.0, [0.2, 1.3, -0.4]))
        poses = poll_until(source, 1, timeout_s=5.0)
    assert len(poses) == 1 and np.allclose(poses[0].position_m, [0.2, 0.4, 1.3])


def test_an_unknown_space_is_refused_by_closing_the_socket(source):
    with (
        websockets_client.connect(ws_url(source, "space=eyes")) as socket,
        pytest.raises(Exception, match="1008"),
    ):
        socket.recv(timeout=5)
    assert source.poll() is None and source.stats().received == 0


def test_https_with_a_self_signed_certificate(tmp_path):
    openssl = shutil.which("openssl")
    if openssl is None:
        pytest.skip("needs the openssl command to make a certificate")
    cert, key = tmp_path / "cert.pem", tmp_path / "key.pem"
    subprocess.run(
        [openssl, "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "1", "-subj",
         "/CN=localhost", "-addext", "subjectAltName=IP:127.0.0.1", "-keyout", str(key),
         "-out", str(cert)],
        check=True, capture_output=True,
    )  # fmt: skip
    source = source_from_spec("webxr://127.0.0.1:0", tls=TlsFiles(str(cert), str(key)))
    try:
        assert isinstance(source, WebXrPoseSource) and source.url.startswith("https://")
        context = ssl.create_default_context(cafile=str(cert))
        with urllib.request.urlopen(source.url, timeout=5, context=context) as reply:
            assert reply.status == 200
    finally:
        source.close()


def test_a_missing_certificate_is_one_clear_error(tmp_path):
    with pytest.raises(InputError, match="cannot load them"):
        WebXrPoseSource(port=0, tls=TlsFiles(str(tmp_path / "no.pem"), str(tmp_path / "no.key")))


def test_the_spec_forms_and_a_port_in_use(source):
    host, port = source.address
    with pytest.raises(InputError, match="cannot serve"):
        source_from_spec(f"webxr://{host}:{port}")
    with pytest.raises(InputError, match="webxr source only"):
        source_from_spec("udp://127.0.0.1:0", tls=TlsFiles("a", "b"))
    with pytest.raises(InputError, match="host and a port"):
        source_from_spec("webxr://127.0.0.1")


def test_a_frame_over_the_socket_bound_is_counted_as_dropped(source):
    # A review: a 70,000-byte frame made the library close the socket (1009), uncounted: the
    # summary read "40 poses, 0 dropped" although the docs say such a message is counted.
    with websockets_client.connect(ws_url(source)) as socket:
        socket.send(message(0.0, [0.0, 1.0, 0.0]))
        assert len(poll_until(source, 1, timeout_s=5.0)) == 1
        socket.send("x" * 70_000)
        with pytest.raises(Exception, match="1009"):
            socket.recv(timeout=5)
    deadline = time.monotonic() + 5.0
    while source.stats().dropped == 0 and time.monotonic() < deadline:
        source.poll()
        time.sleep(0.02)
    assert source.stats().received == 2 and source.stats().dropped == 1

"""The live view: `slung run --live` serves the log's topics over Foxglove's WebSocket protocol,
and a headless client (the `websockets` package, subprotocol foxglove.sdk.v1) subscribes to
/slung/state and decodes a message with the schema the server advertised."""

from __future__ import annotations

import asyncio
import base64
import json
import socket
import struct
import subprocess

import pytest

from conftest import SCENARIOS

websockets = pytest.importorskip("websockets")
descriptor_pb2 = pytest.importorskip("google.protobuf.descriptor_pb2")
from google.protobuf import descriptor_pool, message_factory  # noqa: E402


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


async def first_state_message(port: int, topic: str = "/slung/state"):
    """Connects (retrying while the server starts), subscribes to `topic` and returns its
    advertised channel and the first message's subscription id, timestamp and payload."""
    for _ in range(200):
        try:
            ws = await websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"])
            break
        except OSError:
            await asyncio.sleep(0.05)
    else:
        raise AssertionError("the live server never listened")
    async with ws:
        assert ws.subprotocol == "foxglove.sdk.v1"
        channels: dict[str, dict] = {}
        while topic not in channels:
            frame = await ws.recv()
            if isinstance(frame, str):
                message = json.loads(frame)
                if message["op"] == "advertise":
                    channels.update({c["topic"]: c for c in message["channels"]})
        state = channels[topic]
        await ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 7, "channelId": state["id"]}]}))
        while True:
            frame = await ws.recv()
            # Binary message data: opcode 1, subscription id (u32), timestamp (u64, ns), payload.
            if isinstance(frame, bytes) and frame[0] == 1:
                subscription, timestamp = struct.unpack_from("<IQ", frame, 1)
                return channels, state, subscription, timestamp, frame[13:]


def decode(channel: dict, name: str, payload: bytes):
    """Decodes `payload` with the `FileDescriptorSet` the server advertised on `channel`."""
    files = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(channel["schema"]))
    pool = descriptor_pool.DescriptorPool()
    for f in files.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(name)).FromString(payload)


def live_first_message(slung_cli, scenario: str, topic: str):
    """Flies `scenario` live at 4x real time and returns what `first_state_message` got of
    `topic`, once the run has ended well."""
    port = free_port()
    run = subprocess.Popen(
        [slung_cli, "run", str(SCENARIOS / scenario), "--live", f"127.0.0.1:{port}", "--speed", "4", "-q"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        got = asyncio.run(asyncio.wait_for(first_state_message(port, topic), timeout=60))
    finally:
        _, stderr = run.communicate(timeout=120)
    assert run.returncode == 0, stderr
    return got


def test_a_live_run_serves_its_state_to_a_headless_foxglove_client(slung_cli):
    channels, state, subscription, timestamp, payload = live_first_message(slung_cli, "paper-exp1.toml", "/slung/state")
    # The log's topics and schemas.
    assert {"/slung/state", "/slung/scene", "/tf", "/slung/clearance"} <= set(channels)
    assert state["encoding"] == "protobuf" and state["schemaName"] == "slung.State"
    assert channels["/slung/scene"]["schemaName"] == "foxglove.SceneUpdate"
    assert subscription == 7
    message = decode(state, "slung.State", payload)
    # Stamped with the simulated time, as in the log; experiment 1 starts at rest at 1.1 m.
    assert timestamp == round(message.t * 1e9)
    assert 0.0 <= message.t < 20.0
    assert abs(message.z - 1.1) < 0.2, message


def test_a_live_team_serves_its_rows_with_every_vehicle(slung_cli):
    channels, team, _, timestamp, payload = live_first_message(slung_cli, "coop-two-exp3.toml", "/slung/team")
    assert {"/slung/team", "/slung/scene", "/tf"} <= set(channels)
    assert "/slung/state" not in channels
    assert team["encoding"] == "protobuf" and team["schemaName"] == "slung.TeamState"
    message = decode(team, "slung.TeamState", payload)
    assert timestamp == round(message.t * 1e9)
    # Each vehicle on its 0.873 m cable from the load.
    for name in ("front", "back"):
        offset = [getattr(message, f"{name}_{a}") - getattr(message, f"load_{a}") for a in "xyz"]
        assert abs(sum(d * d for d in offset) ** 0.5 - 0.873) < 1e-9


def test_a_live_address_in_use_is_bad_input(slung_cli):
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        done = subprocess.run(
            [slung_cli, "run", str(SCENARIOS / "paper-exp1.toml"), "--live", f"127.0.0.1:{port}", "-q"],
            capture_output=True,
            text=True,
        )
    assert done.returncode == 2, done.stderr
    assert f"cannot serve the live view on 127.0.0.1:{port}" in done.stderr


def test_scenario_run_live_serves_the_same_view_from_python():
    import threading

    import slung

    port = free_port()
    scenario = slung.Scenario.from_path(str(SCENARIOS / "paper-exp1.toml"))
    result = {}
    # The run releases the GIL, so the client runs beside it in this process.
    runner = threading.Thread(target=lambda: result.update(run=scenario.run(live=f"127.0.0.1:{port}", speed=4.0)))
    runner.start()
    try:
        channels, state, _, timestamp, payload = asyncio.run(asyncio.wait_for(first_state_message(port), timeout=60))
    finally:
        runner.join(timeout=120)
    assert state["schemaName"] == "slung.State" and payload
    assert result["run"].summary["outcome"] == "delivered"
    with pytest.raises(ValueError, match="ADDR:PORT"):
        scenario.run(live="not an address")

"""What the live view costs a run flown as fast as it can (docs/performance.md):

    cargo build --release
    python crates/python/benches/live_overhead.py [ROUNDS]

Needs the `websockets` package. Each round times `slung run` of a 3,000 s hover with no log,
then the same run with `--live --speed max` and one headless client subscribed to every
channel (connected while the server starts, before the first step), and prints the median of
the rounds' ratios: the two runs of a round share the machine's slow and fast spells.
"""

from __future__ import annotations

import asyncio
import json
import pathlib
import socket
import statistics
import subprocess
import sys
import threading
import time

import websockets

ROOT = pathlib.Path(__file__).resolve().parents[3]
SLUNG = ROOT / "target" / "release" / "slung"
RUN = ["run", str(ROOT / "scenarios" / "paper-load-stabilisation.toml"), "--set", "duration_s=3000", "-q"]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


async def drain(port: int, received: list[int]) -> None:
    """Connects as soon as the server listens, subscribes to everything, counts messages."""
    while True:
        try:
            ws = await websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"], max_size=None)
            break
        except OSError:
            await asyncio.sleep(0.002)
    count = 0
    try:
        async with ws:
            async for frame in ws:
                if isinstance(frame, str):
                    message = json.loads(frame)
                    if message["op"] == "advertise":
                        subscriptions = [{"id": c["id"], "channelId": c["id"]} for c in message["channels"]]
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": subscriptions}))
                else:
                    count += 1
    except websockets.ConnectionClosed:
        pass
    received.append(count)


def timed(args: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run([str(SLUNG), *args], check=True)
    return time.perf_counter() - start


def main() -> None:
    rounds = int(sys.argv[1]) if len(sys.argv) > 1 else 12
    ratios = []
    for _ in range(rounds):
        plain = timed(RUN)
        port, received = free_port(), []
        client = threading.Thread(target=lambda: asyncio.run(drain(port, received)))
        client.start()
        live = timed([*RUN, "--live", f"127.0.0.1:{port}", "--speed", "max"])
        client.join()
        ratios.append(live / plain)
        print(f"no live {plain:.3f} s, live + client {live:.3f} s ({received[0]} messages received)")
    print(f"median ratio of {rounds} rounds: {statistics.median(ratios):.3f}")


if __name__ == "__main__":
    main()

"""Example 4: a sensor platform's vital signs through the sensor node, read over its REST API.

A sensor node (the robot's) receives the platform's signed UDP broadcasts, checks them against
the platform's key, stores them with the RSSI it measured, and serves them over HTTP to callers
with a token. Everything here runs on 127.0.0.1 with ports chosen by the operating system.

Run: .venv/bin/python examples/04_sensor_node.py   (writes keys.json and node.db)
"""

import time

import httpx

from hotcold.iot.keys import add_platform
from hotcold.iot.node import NodeConfig, start_node
from hotcold.iot.platform import SensorPlatform, run_platform
from hotcold.iot.rssi import RadioModelRssi, StaticPositions
from hotcold.iot.vitals import parse_events


def main() -> None:
    key = add_platform("keys.json", "P1")  # the platform's key, shared with the node
    # the node's RSSI: the radio model between fixed positions (a real node measures it)
    positions = StaticPositions(robot=(0.0, 0.0), targets={"P1": (8.0, 6.0)})
    with start_node(
        NodeConfig(db="node.db", keys="keys.json", rssi=RadioModelRssi(positions))
    ) as node:
        reader = node.node.tokens.create("dashboard", ["read"])  # a read-only token
        platform = SensorPlatform("P1", key, seed=1, events=parse_events("fall@0.5"))
        sent = run_platform(platform, node.udp_address, interval_s=0.1, count=10)
        headers = {"Authorization": f"Bearer {reader}"}
        with httpx.Client(base_url=node.url, headers=headers, trust_env=False) as api:
            for _ in range(50):  # the last packet may still be on its way: wait up to 5 s
                page = api.get("/v1/things/P1/observations", params={"limit": 100}).json()
                if len(page["items"]) == sent:
                    break
                time.sleep(0.1)
            latest = api.get("/v1/things/P1/latest").json()
            refused = api.post("/v1/ingest", json={"observations": []}).status_code
    print(f"sent {sent} packets; the node stored {len(page['items'])}")
    readings = latest["readings"]
    print(
        f"latest: heart rate {readings['heart_rate_bpm']} bpm, SpO2 {readings['spo2_pct']} %, "
        f"position {readings['body_position']}, RSSI at the robot {latest['rssi_dbm']:.1f} dBm"
    )
    print(f"the read-only token may not ingest: HTTP {refused}")


if __name__ == "__main__":
    main()

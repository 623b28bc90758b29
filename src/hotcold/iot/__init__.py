"""The IoT system: the regional network (sensor platform, sensor node, storage, relaying) and
the global network (Biospaces hosting Biobots, discovery, federation, end-user systems).

Layers, each importing only those below it::

    demo (the whole system on loopback)
    biospace (Biobots, service registry, federation, dashboard)    client (end-user system)
    biobot (one node's sensor-data service)    services (registry)    discovery (DNS-SD)
    node (UDP ingress, REST + SSE over FastAPI)    relay (store-and-forward upstream)
    platform (the person's device)                 rssi_source (the robot's RSSI from a node)
    store (SQLite observations)   auth (bearer tokens)   packet + keys (the wire format)
    vitals (physiological generator)    sse (the event-stream format)    serving (uvicorn)

The simulator never imports this package; the CLI imports it lazily inside its commands.
"""

__all__ = [
    "auth",
    "biobot",
    "biospace",
    "client",
    "demo",
    "discovery",
    "keys",
    "node",
    "packet",
    "platform",
    "relay",
    "rssi_source",
    "serving",
    "services",
    "sse",
    "store",
    "vitals",
]

"""The IoT system: the regional network (sensor platform, sensor node, storage, relaying) and
the global network (Biospaces hosting Biobots, discovery, federation, end-user systems).

Layers, each importing only those below it::

    demo (the whole system on loopback)
    biospace (Biobots, service registry, federation, dashboard)    client (end-user system)
    biobot (one node's sensor-data service)   services (registry)   discovery (DNS-SD)
    node (UDP ingress, the running service)   relay (store-and-forward upstream)
    api (REST + SSE routes)   hub (live fan-out)   models (the REST contract's JSON)
    platform (the person's device)   rssi (what the node attaches)   rssi_source (the robot's)
    store (SQLite observations)   auth (bearer tokens)   packet + keys (the wire format)
    vitals (physiological generator)   errors   sse (the event-stream format)   serving

The simulator never imports this package; the CLI imports it lazily inside its commands.
"""

__all__ = [
    "api",
    "auth",
    "biobot",
    "biospace",
    "client",
    "demo",
    "discovery",
    "errors",
    "hub",
    "keys",
    "models",
    "node",
    "packet",
    "platform",
    "relay",
    "rssi",
    "rssi_source",
    "serving",
    "services",
    "sse",
    "store",
    "vitals",
]

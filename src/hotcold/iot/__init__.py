"""The regional network of the IoT system: sensor platform, sensor node, storage, relaying.

Layers, each importing only those below it::

    node (UDP ingress, the running service)   relay (store-and-forward upstream)
    api (REST + SSE routes)   hub (live fan-out)   models (the REST contract's JSON)
    platform (the person's device)   rssi (what the node attaches)   rssi_source (the robot's)
    store (SQLite observations)   auth (bearer tokens)   packet + keys (the wire format)
    vitals (physiological generator)   errors

The simulator never imports this package; the CLI imports it lazily inside its commands.
"""

__all__ = [
    "api",
    "auth",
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
    "store",
    "vitals",
]

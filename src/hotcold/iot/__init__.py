"""The regional network of the IoT system: sensor platform, sensor node, storage, relaying.

Layers, each importing only those below it::

    node (UDP ingress, REST + SSE over FastAPI)    relay (store-and-forward upstream)
    platform (the person's device)                 rssi_source (the robot's RSSI from a node)
    store (SQLite observations)   auth (bearer tokens)   packet + keys (the wire format)
    vitals (physiological generator)

The simulator never imports this package; the CLI imports it lazily inside its commands.
"""

__all__ = [
    "auth",
    "keys",
    "node",
    "packet",
    "platform",
    "relay",
    "rssi_source",
    "store",
    "vitals",
]

"""The REST contract's JSON objects as pydantic models (the OpenAPI schema is made from them).

The same models validate what a relaying node posts to ``/v1/ingest``: an observation from
upstream is held to the ranges a packet is held to (``packet.VITALS``).
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, create_model

from hotcold.iot.keys import PLATFORM_ID_RE
from hotcold.iot.packet import BODY_POSITIONS, ECG_LIMIT_MV, MAX_ECG_SAMPLES, MAX_SEQ, VITALS

__all__ = [
    "Datastream",
    "Health",
    "IngestBatch",
    "IngestResult",
    "IngestedObservation",
    "ObservationModel",
    "ObservationPage",
    "Point",
    "ReadingsModel",
    "Thing",
]

MAX_INGEST_BATCH = 1000
ThingId = Annotated[str, Field(pattern=f"^{PLATFORM_ID_RE.pattern}$", description="platform id")]
Finite = Annotated[float, Field(allow_inf_nan=False)]
EcgSample = Annotated[float, Field(ge=-ECG_LIMIT_MV, le=ECG_LIMIT_MV, allow_inf_nan=False)]


class UdpHealth(BaseModel):
    rcvbuf_bytes: int = Field(description="the socket's receive buffer (SO_RCVBUF) [bytes]")
    kernel_drops: int | None = Field(
        description="datagrams the kernel dropped on a full buffer since the socket was made "
        "(Linux: /proc/net/udp; null where unknown)"
    )
    queued_bytes: int | None = Field(description="bytes waiting in the receive queue [bytes]")


class StreamHealth(BaseModel):
    open: int = Field(description="open streams")
    max_per_token: int = Field(description="open streams one token may hold")
    refused: int = Field(description="streams refused since start: their token held the cap")


class Health(BaseModel):
    status: Literal["ok"] = "ok"
    node_id: str
    platforms: int = Field(description="platforms with stored observations")
    stored: int = Field(description="observations in the store")
    rejected: dict[str, int] = Field(description="datagrams rejected since start, by reason")
    store_failures: int = Field(
        default=0,
        description="observations lost since start: the store refused their batch "
        "(e.g. a full disk)",
    )
    udp: UdpHealth | None = Field(
        default=None, description="the kernel's view of the node's UDP socket"
    )
    streams: StreamHealth | None = None


class Thing(BaseModel):
    id: str
    name: str
    last_seen: float = Field(description="receive time of the newest observation [Unix s]")
    datastreams: list[str]


class Datastream(BaseModel):
    name: str
    unit: str
    description: str


_reading_fields = {
    v.name: (
        float,
        Field(ge=v.lo, le=v.hi, allow_inf_nan=False, description=f"{v.description} [{v.unit}]"),
    )
    for v in VITALS
}
ReadingsModel = create_model(
    "Readings",
    __config__=ConfigDict(extra="forbid"),
    **_reading_fields,
    ecg_mv=(
        list[EcgSample],
        Field(min_length=1, max_length=MAX_ECG_SAMPLES, description="ECG samples [mV]"),
    ),
    body_position=(Literal[BODY_POSITIONS], Field(description="body position class")),  # type: ignore[valid-type]
)
ReadingsModel.__doc__ = "The e-health readings of one packet."


class Point(BaseModel):
    model_config = ConfigDict(extra="forbid")
    x: Finite
    y: Finite


class _ObservationFields(BaseModel):
    model_config = ConfigDict(extra="forbid")
    thing: ThingId
    seq: int = Field(ge=0, le=MAX_SEQ)
    time: float = Field(gt=0, le=2.0**53 / 1000, description="the platform's clock [Unix s]")
    received: float = Field(gt=0, le=2.0**53 / 1000, description="receive time at the node")
    rssi_dbm: float | None = Field(ge=-200, le=50, allow_inf_nan=False)
    readings: ReadingsModel  # type: ignore[valid-type]
    robot: Point | None = None
    target: Point | None = None


NodeName = Annotated[
    str, Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,62}$", description="a node's id")
]
TokenName = Annotated[str, Field(min_length=1, max_length=64, description="a token's name")]


class ObservationModel(_ObservationFields):
    """One stored observation; ``id`` is its place in the node's store (the SSE event id)."""

    id: int = Field(ge=1)
    verified_by: NodeName | None = Field(
        default=None, description="the node that checked the platform's HMAC (null: none did)"
    )
    relayed_by: TokenName | None = Field(
        default=None, description="the ingest token that posted it here (null: received here)"
    )
    provenance: Literal["verified", "relayed-unverified"] = Field(
        default="relayed-unverified",
        description="verified: a node checked its HMAC (verified_by); relayed-unverified: "
        "posted with no node's check behind it",
    )


class IngestedObservation(_ObservationFields):
    """An observation posted by a relaying node (its upstream id, ``relayed_by`` and
    ``provenance``, if any, are ignored: this node records the token that posted it, and the
    provenance follows from ``verified_by``)."""

    id: int | None = Field(default=None, ge=0)
    verified_by: NodeName | None = Field(
        default=None, description="the node that checked the platform's HMAC, if one did"
    )
    relayed_by: TokenName | None = None
    provenance: Literal["verified", "relayed-unverified"] | None = None


class ObservationPage(BaseModel):
    items: list[ObservationModel]
    next_after_id: int | None = Field(
        description="pass as after_id for the next page; null when this page is the last"
    )


class IngestBatch(BaseModel):
    model_config = ConfigDict(extra="forbid")
    observations: list[IngestedObservation] = Field(max_length=MAX_INGEST_BATCH)


class IngestResult(BaseModel):
    accepted: int = Field(description="observations newly stored")
    duplicates: int = Field(description="observations already stored (same thing and seq)")

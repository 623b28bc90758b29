"""OpenAPI-driven fuzzing (schemathesis) of the node's REST API over real HTTP: no request,
valid or not, gets a 5xx, and every 2xx body matches the published schema. Bounded: a few
examples per operation and a time budget."""

from __future__ import annotations

import time

import httpx
import pytest
import schemathesis
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
from schemathesis.checks import not_a_server_error
from schemathesis.specs.openapi.checks import response_schema_conformance

from hotcold.iot.node import NodeConfig, start_node
from iot_helpers import KEYS, Sender, auth, wait_until

BUDGET_S = 15.0
EXAMPLES = 20


@pytest.fixture(scope="module")
def node(tmp_path_factory):
    n = start_node(NodeConfig(db=tmp_path_factory.mktemp("fuzz") / "n.db", keys=KEYS))
    s = Sender("P1", KEYS["P1"], n.udp_address)
    s.send(20)
    wait_until(lambda: n.node.store.count() == 20, what="seed data")
    yield n
    n.stop()


def test_schema_is_the_contract(node) -> None:
    schema = httpx.get(node.url + "/openapi.json", headers=auth(node.admin_token)).json()
    paths = schema["paths"]
    assert set(paths) == {
        "/health",
        "/v1/things",
        "/v1/things/{thing}/datastreams",
        "/v1/things/{thing}/observations",
        "/v1/things/{thing}/latest",
        "/v1/stream",
        "/v1/ingest",
    }
    obs = schema["components"]["schemas"]["ObservationModel"]["properties"]
    assert {
        "id",
        "thing",
        "seq",
        "time",
        "received",
        "rssi_dbm",
        "readings",
        "robot",
        "target",
        "verified_by",
        "relayed_by",
        "provenance",
    } == set(obs)
    params = {p["name"] for p in paths["/v1/things/{thing}/observations"]["get"]["parameters"]}
    assert params == {"thing", "since", "until", "after_id", "limit"}
    assert "HTTPBearer" in schema["components"]["securitySchemes"]


def test_fuzzed_requests_get_no_server_error(node) -> None:
    token = node.admin_token
    schema = schemathesis.openapi.from_url(node.url + "/openapi.json", headers=auth(token))
    start = time.monotonic()
    tried = 0
    for result in schema.exclude(path="/v1/stream").get_all_operations():
        op = result.ok()
        # past the time budget, the remaining operations get a token few examples
        examples = EXAMPLES if time.monotonic() - start < BUDGET_S else 3

        @settings(max_examples=examples, deadline=None, database=None,
                  phases=[Phase.explicit, Phase.generate],
                  suppress_health_check=list(HealthCheck))  # fmt: skip
        @given(case=op.as_strategy(), known=st.booleans())
        def run(case, known: bool) -> None:
            if known and case.path_parameters and "thing" in case.path_parameters:
                case.path_parameters = {"thing": "P1"}  # a thing with data, half the time
            for headers in (auth(token), {}):
                response = case.call(base_url=node.url, headers=headers, timeout=10)
                case.validate_response(
                    response, checks=[not_a_server_error, response_schema_conformance]
                )
                if not headers:
                    assert response.status_code == 401

        run()
        tried += 1
    assert tried == 6


@settings(max_examples=15, deadline=None, database=None, suppress_health_check=list(HealthCheck))
@given(
    thing=st.one_of(st.none(), st.text(max_size=40)),
    last=st.one_of(st.none(), st.text(max_size=25), st.integers(-5, 2**64).map(str)),
)
def test_fuzzed_stream_requests_get_no_server_error(node, thing, last) -> None:
    headers = auth(node.admin_token)
    if last is not None:
        headers["Last-Event-ID"] = last
    params = {} if thing is None else {"thing": thing}
    try:
        with httpx.stream("GET", node.url + "/v1/stream", headers=headers, params=params,
                          timeout=5) as r:  # fmt: skip
            assert r.status_code < 500
            if r.status_code == 200:
                assert next(r.iter_bytes()).startswith(b"retry:")
    except (httpx.InvalidURL, httpx.LocalProtocolError, UnicodeEncodeError):
        pass  # the client refuses to send such a header or URL: nothing reached the node


_value = st.one_of(
    st.none(),
    st.integers(-(2**70), 2**70).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.text(max_size=12),
)


@settings(max_examples=25, deadline=None, database=None, suppress_health_check=list(HealthCheck))
@given(
    since=_value, until=_value, after_id=_value, limit=_value, thing=st.sampled_from(["P1", "P2"])
)
def test_fuzzed_queries_of_a_known_thing_get_no_server_error(
    node, since, until, after_id, limit, thing
) -> None:
    given_params = dict(since=since, until=until, after_id=after_id, limit=limit)
    params = {k: v for k, v in given_params.items() if v is not None}
    r = httpx.get(node.url + f"/v1/things/{thing}/observations", params=params,
                  headers=auth(node.admin_token), timeout=10)  # fmt: skip
    assert r.status_code in (200, 404, 422), r.text
    if r.status_code == 200:
        items = r.json()["items"]
        assert all(o["thing"] == thing for o in items)
        # the API reads the limit as pydantic's lax int does ("1.0" is 1)
        assert len(items) <= (int(float(limit)) if limit is not None else 100)

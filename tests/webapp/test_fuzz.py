"""The API fuzzed (schemathesis, every phase) against a running server, and the answers the
fuzzing showed were wrong: each refused with a documented status and a body that matches its
documented schema. The long run is bench/fuzz.py."""

from __future__ import annotations

import importlib.util
import json
import urllib.error
import urllib.request
from pathlib import Path

import jsonschema
import pytest

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("bench_fuzz", ROOT / "bench" / "fuzz.py")
bench_fuzz = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench_fuzz)


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    work = tmp_path_factory.mktemp("fuzz")
    (work / "data").mkdir()
    with bench_fuzz.serving(work / "data", work / "server.log") as url:
        yield url


@pytest.fixture(scope="module")
def openapi(server):
    return request(server, "GET", "/openapi.json")[1]


def request(url: str, method: str, path: str, body: object = None, data: bytes | None = None,
            content_type: str = "application/json") -> tuple[int, object]:
    """(status, the JSON body) of one request, errors included."""
    if body is not None:
        data = json.dumps(body).encode()
    req = urllib.request.Request(url + path, data=data, method=method,
                                 headers={"Content-Type": content_type} if data is not None else {})
    try:
        with urllib.request.urlopen(req, timeout=120) as r:
            return r.status, json.loads(r.read() or b"null")
    except urllib.error.HTTPError as err:
        return err.code, json.loads(err.read() or b"null")


def conforms(openapi: dict, path: str, method: str, status: int, body: object) -> None:
    """The body matches the schema the OpenAPI documents for this status of this operation."""
    responses = openapi["paths"][path][method]["responses"]
    assert str(status) in responses, f"{method.upper()} {path} answered {status}, not documented"
    schema = responses[str(status)]["content"]["application/json"]["schema"]
    # The schema's $refs point into the document's components: validate against both.
    jsonschema.Draft202012Validator({"components": openapi["components"], **schema}).validate(body)


def test_schemathesis_finds_nothing(server, tmp_path):
    """Every phase on every operation (but the replay page; see bench/fuzz.py): no 5xx, every
    answer documented and matching its schema, every invalid request refused. The bodies that
    would run a trial or a fit are given invalid data only here; bench/fuzz.py gives them
    both."""
    figures = bench_fuzz.fuzz(server, tmp_path, max_examples=8, seconds=30, seed=1, expensive_negative_only=True)
    assert figures["cases"] > 100, figures.get("output")
    assert figures["failures"] == {} and figures["errors"] == 0, figures.get("output")


def test_an_error_answer_matches_its_documented_schema(server, openapi):
    status, body = request(server, "GET", "/api/runs/no-such-run")
    assert status == 404 and body == {"detail": "no run has the id 'no-such-run'"}
    conforms(openapi, "/api/runs/{run_id}", "get", status, body)
    status, body = request(server, "GET", "/api/sessions/no-such-session/series?topic=/trial/phase&start=2&end=1")
    assert status == 422 and body == {"detail": "end must not be before start"}
    conforms(openapi, "/api/sessions/{session_id}/series", "get", status, body)


def test_every_documented_error_has_a_schema(openapi):
    """An API error is JSON with its schema; a page (its answer text/html) answers its errors as pages."""
    def answers(operation, status):
        return operation["responses"].get(status, {}).get("content", {})

    missing = [f"{method.upper()} {path} {status}" for path, operations in openapi["paths"].items()
               for method, operation in operations.items() for status in operation["responses"]
               if status[:1] in "45" and "application/json" not in answers(operation, status)
               and not ("text/html" in answers(operation, "200") and "text/html" in answers(operation, status))]
    assert missing == []
    assert "text/html" in answers(openapi["paths"]["/replay"]["get"], "429")  # what a refused page really sends


def test_a_body_that_is_not_json_is_a_documented_400(server, openapi):
    status, body = request(server, "POST", "/api/runs", data=b"S\xff")
    assert status == 400
    conforms(openapi, "/api/runs", "post", status, body)


def test_a_series_topic_is_one_of_its_choices(server, openapi):
    topic = next(p for p in openapi["paths"]["/api/sessions/{session_id}/series"]["get"]["parameters"]
                 if p["name"] == "topic")
    assert "/trial/phase" in topic["schema"]["enum"] and "/camera/image" not in topic["schema"]["enum"]
    status, body = request(server, "GET", "/api/sessions/no-such-session/series?topic=")
    assert status == 422 and body["detail"][0]["loc"] == ["query", "topic"]


@pytest.mark.parametrize("body, field", [({"seed": False}, "seed"), ({"seed": 3.5}, "seed"),
                                         ({"seed": "3"}, "seed"), ({"seed": 3, "bogus": 1}, "bogus")])
def test_a_run_body_is_strict(server, body, field):
    status, answer = request(server, "POST", "/api/runs", body)
    assert status == 422
    assert [d["loc"] for d in answer["detail"]] == [["body", field]]


def test_an_integral_number_is_an_integer(server):
    """JSON Schema's integer (what the OpenAPI says seed is) takes 3.0: a client that sends it
    gets the run of seed 3."""
    status, result = request(server, "POST", "/api/runs", {"seed": 3.0, "occluded_marker": 2.0, "paper": "paper-sim",
                                                         "trigger": "open-loop"})
    assert status == 201, result
    assert result["config"]["seed"] == 3 and result["config"]["occluded_marker"] == 2


@pytest.mark.parametrize("body, field", [({"max_iterations": True}, "max_iterations"), ({"scan": 1}, "scan"),
                                         ({"max_iterations": "3"}, "max_iterations"), ({"bogus": 1}, "bogus")])
def test_a_fit_body_is_strict(server, body, field):
    status, answer = request(server, "POST", "/api/sessions/no-such-session/fit", body)
    assert status == 422
    assert [d["loc"] for d in answer["detail"]] == [["body", field]]


def test_a_session_is_answered_as_documented(tmp_path):
    """An upload, the listing and a session's summary: each body matches the schema the
    OpenAPI documents, and that schema names the fields a client reads."""
    from fastapi.testclient import TestClient

    from webapp.config import Settings
    from webapp.main import create_app

    app = create_app(Settings(data_dir=tmp_path))  # no lifespan: these routes need no simulation
    client = TestClient(app)
    doc = app.openapi()
    sample = ROOT / "sessions" / "one-handed-A4-open-loop.mcap"
    up = client.post("/api/sessions", files={"file": (sample.name, sample.read_bytes(), "application/octet-stream")})
    assert up.status_code == 201, up.text
    conforms(doc, "/api/sessions", "post", 201, up.json())
    listing = client.get("/api/sessions")
    conforms(doc, "/api/sessions", "get", 200, listing.json())
    one = client.get(f"/api/sessions/{up.json()['id']}")
    conforms(doc, "/api/sessions/{session_id}", "get", 200, one.json())
    info = doc["components"]["schemas"]["SessionInfo"]
    assert {"id", "kind", "deletable", "outcome", "duration_s", "topics"} <= set(info["required"])
    assert one.json()["kind"] == "upload" and one.json()["outcome"]["success"] is not None

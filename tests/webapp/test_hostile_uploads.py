"""Uploads made to hurt (tests/log/hostile.py builds each): every one is a 400 that names
what the file claimed and the limit it passed, nothing of it is stored or listed, and the
server goes on answering."""

from __future__ import annotations

import lz4.frame
import pytest
from fastapi.testclient import TestClient

from paperviz.log.limits import MAX_CHUNK_INDEXES, MAX_CHUNK_RECORDS, MAX_JSON_ITEMS
from tests.log.hostile import (MiB, chunk, deep_json, image_payload, many_values_json, mcap, message_records,
                               millions_of_tiny_messages,
                               one_message_file, png_header, tiny_message_records, with_channel, zstd_stream)
from tests.waiting import wait_until
from webapp.config import Settings
from webapp.main import create_app


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("data")


@pytest.fixture(scope="module")
def client(data_dir):
    with TestClient(create_app(Settings(data_dir=data_dir, max_simulations=1))) as c:
        wait_until(lambda: c.get("/api/health").json()["status"] == "ok")
        yield c


def one():
    return with_channel(message_records([b'{"phase": "grip"}']))


def lz4_zeros(n: int) -> bytes:
    c = lz4.frame.LZ4FrameCompressor()
    return c.begin() + b"".join(c.compress(bytes(MiB)) for _ in range(n // MiB)) + c.flush()


HOSTILE = {
    "claims-4GiB": (lambda: mcap([chunk(one(), declared=4 << 30)]), "claims 4294967296 bytes (4.0 GiB) uncompressed"),
    "zstd-bomb": (lambda: mcap([chunk(bytes(60 * MiB))]), "claims 62914560 bytes (60.0 MiB) uncompressed"),
    "lz4-bomb": (lambda: mcap([chunk(one(), "lz4", declared=200 * MiB, data=lz4_zeros(200 * MiB))]),
                 "(MAX_CHUNK_BYTES)"),
    "zstd-past-its-size": (lambda: mcap([chunk(one(), declared=MiB, data=zstd_stream(256 * MiB))]),
                           "decompresses to more than the 1048576 bytes it declares"),
    "tiny-messages": (lambda: mcap([chunk(with_channel(tiny_message_records(MAX_CHUNK_RECORDS + 1)))],
                                   message_count=MAX_CHUNK_RECORDS + 1), "(MAX_CHUNK_RECORDS)"),
    "millions-of-messages": (lambda: mcap(millions_of_tiny_messages(150_000, 7), message_count=10),
                             "(MAX_MESSAGES)"),  # each chunk within its limit; the statistics understate
    "a-billion-messages": (lambda: mcap([chunk(one())], message_count=10 ** 9), "claims 1000000000 messages"),
    "too-many-chunks": (lambda: mcap([chunk(one())], repeat_index=MAX_CHUNK_INDEXES + 1), "(MAX_CHUNK_INDEXES)"),
    "nested-json": (lambda: one_message_file(deep_json(40)), "nests deeper than the limit of 32 levels"),
    "a-million-values": (lambda: one_message_file(many_values_json(MAX_JSON_ITEMS + 10)), "(MAX_JSON_ITEMS)"),
    "absurd-image": (lambda: one_message_file(image_payload(png_header(100_000, 100_000)), "/camera/image"),
                     "declares a 100000×100000 image"),
}


def listed(client) -> set[str]:
    return {s["id"] for s in client.get("/api/sessions").json()["sessions"]}


@pytest.mark.parametrize("kind", HOSTILE)
def test_a_hostile_upload_is_a_400_naming_the_limit_and_nothing_is_kept(client, data_dir, kind):
    make, words = HOSTILE[kind]
    before = listed(client)
    r = client.post("/api/sessions", files={"file": (f"{kind}.mcap", make(), "application/octet-stream")})
    assert r.status_code == 400, r.text
    detail = r.json()["detail"]
    assert words in detail and f"'{kind}.mcap'" in detail
    assert listed(client) == before
    assert not list((data_dir / "uploads").glob("*"))  # not stored, and no temporary file left behind
    assert client.get("/api/health").status_code == 200


def test_a_good_upload_after_the_hostile_ones_is_stored(client):
    r = client.post("/api/sessions", files={"file": ("ok.mcap", one_message_file(b'{"phase": "grip"}'),
                                                     "application/octet-stream")})
    assert r.status_code in (200, 201), r.text
    assert r.json()["id"] in listed(client)

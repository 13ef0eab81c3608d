"""What a file may make paperviz allocate or spend: the budgets, in one place.

A log, a bag or an upload is input from anyone. Every size or count a file declares is
checked against these limits before anything of that size is allocated, and a file past
one is refused with LimitExceeded (a LogError naming the file, the record, what it claimed
and the limit). docs/log-format.md ("Hostile files: what a file may cost") states what
they add up to: the memory and time one file can cost.
"""

from __future__ import annotations

import json
from pathlib import Path

from paperviz.log.errors import LogError

MiB = 1 << 20

MAX_RECORD_BYTES = 64 * MiB  # one MCAP record's body (a chunk as stored, a metadata record, a message outside chunks)
MAX_CHUNK_BYTES = 64 * MiB  # a chunk's records, uncompressed (paperviz writes 1 MiB chunks)
MAX_CHUNK_RATIO = 1000  # uncompressed / compressed a chunk may declare above RATIO_FLOOR_BYTES
RATIO_FLOOR_BYTES = 16 * MiB  # (small chunks of repetitive data may compress further)
MAX_CHUNK_RECORDS = 200_000  # records in one chunk: each parsed message costs ~200 bytes of Python objects
MAX_MESSAGES = 1_000_000  # messages in one file (declared or met): reading one costs 10–35 µs, so ≤ ~35 s a file
MAX_MERGE_MESSAGES = 2 * MAX_CHUNK_RECORDS  # messages held at once to put chunks overlapping in time in order
MAX_SUMMARY_BYTES = 64 * MiB  # the summary section, read whole
MAX_CHUNK_INDEXES = 100_000  # chunks one summary may index (a 200 MB upload of 1 MiB chunks has ~200)
MAX_JSON_BYTES = 32 * MiB  # one message's JSON payload, before it is parsed
MAX_JSON_ITEMS = 1_000_000  # values in one payload, counted by its commas before parsing (~50 bytes each parsed)
MAX_JSON_DEPTH = 32  # arrays and objects nested in one payload (paperviz's own nest 4 deep)
MAX_IMAGE_PIXELS = 1 << 25  # 33.5 Mpx (an 8K frame): width × height an image may declare
MAX_IMAGE_BYTES = 128 * MiB  # width × height × channels × bytes per sample of the decoded pixels
MESSAGE_OVERHEAD_BYTES = 200  # what one parsed message costs besides its data (counted by the chunk cache)


class LimitExceeded(LogError):
    """A file that declares (or holds) more than a limit of paperviz.log.limits allows:
    names the file, the record, what it claimed and the limit; nothing of the claimed size
    was allocated."""

    def __init__(self, path: str | Path, record: str, claimed: str, limit: str) -> None:
        self.record = record
        self.claimed = claimed
        self.limit = limit
        super().__init__(path, f"{record} claims {claimed}, beyond the limit of {limit}",
                         "refused: a file may not make paperviz allocate or spend more than docs/log-format.md "
                         "('Hostile files') states")


def size_text(n: int) -> str:
    """Bytes for a message: exact, with MiB or GiB beside large ones."""
    if n >= 1 << 30:
        return f"{n} bytes ({n / (1 << 30):.1f} GiB)"
    if n >= MiB:
        return f"{n} bytes ({n / MiB:.1f} MiB)"
    return f"{n} bytes"


def nested_beyond(value, limit: int = MAX_JSON_DEPTH) -> bool:
    """Whether a parsed JSON value nests arrays and objects deeper than limit (iterative, so
    a deep value cannot exhaust the stack here)."""
    stack = [(value, 1)]
    while stack:
        v, depth = stack.pop()
        if depth > limit:
            return True
        children = v.values() if isinstance(v, dict) else v if isinstance(v, list) else ()
        stack.extend((c, depth + 1) for c in children if isinstance(c, (list, dict)))
    return False


class JsonPastLimit(ValueError):
    """JSON text past MAX_JSON_BYTES, MAX_JSON_ITEMS or MAX_JSON_DEPTH (the message says which)."""


def loads_bounded(raw: bytes | str):
    """json.loads within MAX_JSON_BYTES, MAX_JSON_ITEMS and MAX_JSON_DEPTH: JsonPastLimit
    saying which limit, or ValueError saying why the text is not JSON. Size and values are
    counted before parsing, so a huge payload allocates nothing; the parser's own recursion
    bound stops very deep nesting (about 1000 levels, in microseconds), the depth limit
    what nests less."""
    text = raw if isinstance(raw, bytes) else raw.encode("utf-8", "surrogatepass")
    if len(text) > MAX_JSON_BYTES:
        raise JsonPastLimit(f"its JSON is {size_text(len(text))}, beyond the limit of {size_text(MAX_JSON_BYTES)} "
                            f"(MAX_JSON_BYTES)")
    items = text.count(b",")  # base64 has no commas: images cost nothing here
    if items > MAX_JSON_ITEMS:
        raise JsonPastLimit(f"its JSON holds about {items} values, beyond the limit of {MAX_JSON_ITEMS} "
                            f"(MAX_JSON_ITEMS)")
    try:
        value, deep = json.loads(raw), False
    except RecursionError:
        value, deep = None, True
    if deep or (text.count(b"[") + text.count(b"{") > MAX_JSON_DEPTH and nested_beyond(value)):
        raise JsonPastLimit(f"its JSON nests deeper than the limit of {MAX_JSON_DEPTH} levels (MAX_JSON_DEPTH)")
    return value

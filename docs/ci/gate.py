#!/usr/bin/env python3
"""Gate a CI pipeline on paperviz trials run by a paperviz server (docs/ci.md).

    python3 docs/ci/gate.py http://127.0.0.1:8000 docs/ci/runs.json artifacts/

Waits until the server's /api/health says ok, then posts each run of the runs file (JSON:
{"runs": [{"name", "expect": "success"|"failure", "options": {the POST /api/runs body}}]})
to POST /api/runs, one after the other, and keeps in the artifacts folder each run's result
(<name>.json) and its log (<name>.mcap, from GET /api/runs/{id}/log.mcap). Prints one line per
run. Exit 0: every run ended as expected; 1: one did not, or could not be carried out; 2: the
runs file, a run's options or the server are wrong (nothing to judge).

Only Python's standard library: it runs on any CI image that has python3.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

AS_EXPECTED, NOT_AS_EXPECTED, UNUSABLE = 0, 1, 2
OUTCOMES = ("success", "failure")
RUN_TIMEOUT_S = 600  # a trial takes seconds: this allows for a slow runner and a server busy with other runs


class Unusable(Exception):
    """The input or the server cannot give a verdict: exit 2."""


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("server", help="the server's address, e.g. http://127.0.0.1:8000")
    ap.add_argument("runs", type=Path, help="the runs file (JSON)")
    ap.add_argument("artifacts", type=Path, help="the folder for each run's result and log (made if missing)")
    ap.add_argument("--wait-s", type=float, default=300.0, help="how long the server may take to be ready")
    a = ap.parse_args(argv)
    try:
        runs = read_runs(a.runs)
        wait_ready(a.server, a.wait_s)
        a.artifacts.mkdir(parents=True, exist_ok=True)
        verdicts = [gate(a.server, run, a.artifacts) for run in runs]
    except Unusable as err:
        print(f"error: {err}", file=sys.stderr)
        return UNUSABLE
    missed = verdicts.count(False)
    print(f"{len(runs) - missed} of {len(runs)} runs ended as expected; results and logs in {a.artifacts}")
    return AS_EXPECTED if missed == 0 else NOT_AS_EXPECTED


def read_runs(path: Path) -> list[dict]:
    try:
        runs = json.loads(path.read_text())["runs"]
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise Unusable(f"{path}: not a runs file ({err})") from None
    names = set()
    for run in runs:
        if not isinstance(run, dict) or run.get("expect") not in OUTCOMES \
                or not isinstance(run.get("options", {}), dict):
            raise Unusable(f"{path}: each run needs a name, an expect of success or failure, and options: {run!r}")
        name = re.sub(r"[^A-Za-z0-9._-]", "-", str(run.get("name", "")))
        if not name or name in names:
            raise Unusable(f"{path}: each run needs a name of its own: {run!r}")
        names.add(name)
        run["name"] = name
    return runs


def request(url: str, body: dict | None = None, timeout_s: float = 30.0) -> tuple[int, bytes, dict]:
    """(status, body, headers) of a GET, or a POST of body as JSON; an HTTP error is a status too."""
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(url, data=data, headers={"Content-Type": "application/json"} if data else {})
    try:
        with urllib.request.urlopen(req, timeout=timeout_s) as r:
            return r.status, r.read(), dict(r.headers)
    except urllib.error.HTTPError as err:
        return err.code, err.read(), dict(err.headers)


def wait_ready(server: str, wait_s: float) -> None:
    """Until /api/health says ok ("warming" while the kernels compile)."""
    end = time.monotonic() + wait_s
    while True:
        try:
            status, body, _ = request(server + "/api/health", timeout_s=5)
            if status == 200 and json.loads(body)["status"] == "ok":
                return
        except (OSError, ValueError, KeyError):
            pass
        if time.monotonic() > end:
            raise Unusable(f"the server at {server} was not ready within {wait_s:.0f} s")
        time.sleep(1)


def gate(server: str, run: dict, artifacts: Path) -> bool:
    """Post one run, keep its result and log; whether it ended as expected."""
    name, expect = run["name"], run["expect"]
    while True:
        status, body, headers = request(server + "/api/runs", run.get("options", {}), timeout_s=RUN_TIMEOUT_S)
        if status != 429:  # every simulation slot busy: try again when the server says
            break
        time.sleep(float(headers.get("Retry-After", 5)))
    detail = _detail(body)
    if status == 422:
        raise Unusable(f"{name}: the server refused its options: {detail}")
    if status != 201:
        print(f"{name}: could not be carried out (HTTP {status}): {detail}")
        return False
    result = json.loads(body)
    (artifacts / f"{name}.json").write_text(json.dumps(result, indent=2))
    status, log, _ = request(server + result["log"], timeout_s=120)
    if status == 200:
        (artifacts / f"{name}.mcap").write_bytes(log)
    else:
        print(f"{name}: its log could not be fetched (HTTP {status})")
    outcome = "success" if result["success"] else "failure"
    ended = "success" if result["success"] else f"failure ({result['failure']})"
    shapes = " → ".join(result["shape_sequence"])
    print(f"{name}: {ended}, {shapes}; expected {expect}: {'ok' if outcome == expect else 'NOT AS EXPECTED'}")
    return outcome == expect and status == 200


def _detail(body: bytes) -> str:
    try:
        return json.dumps(json.loads(body)["detail"])
    except (ValueError, KeyError, TypeError):
        return body[:200].decode(errors="replace")


if __name__ == "__main__":
    sys.exit(main())

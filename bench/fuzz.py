"""The API fuzzed: schemathesis (v4) against a running `paperviz serve`'s OpenAPI, every phase.

    .venv/bin/python bench/fuzz.py                      # readable lines
    .venv/bin/python bench/fuzz.py --json               # one JSON object, last line of stdout
    .venv/bin/python bench/fuzz.py --seconds 120 --max-examples 30

It starts `paperviz serve` on a loopback port (a fresh data folder, one simulation slot),
then runs schemathesis's examples, coverage, fuzzing and stateful phases on every operation
but the replay page (each GET /replay holds a page's place for 5 s; its 429 past an address's
cap is documented and tested in tests/webapp/test_replay_route.py). The checks: no 5xx
(not_a_server_error), every response conforming to its documented schema, status code and
content type, and every invalid body or parameter refused (negative_data_rejection). Here
every operation gets valid and invalid data, so POST /api/runs runs whole trials (seconds
each): the short run in tests/webapp/test_fuzz.py gives the two expensive bodies (runs, fits)
only invalid data.

`cases`: the test cases schemathesis generated; `server_errors`: the failures of
not_a_server_error; `schema_violations`: those of response_schema_conformance; `failures`:
the failure count per schemathesis code (ST101 …); `failed`: each kind of failure with its
operations; `trials_run`: the runs the server recorded (valid POST /api/runs bodies);
`errors`: requests that errored (a timeout, a dropped connection). Without
--json, schemathesis's own report (a curl line per failure) follows. Target: 0 failures.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import shutil
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path
from typing import Iterator

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from tests.net import Server  # noqa: E402  (the one way a real server is started, tests and benchmarks)

PHASES = ("examples", "coverage", "fuzzing", "stateful")
CHECKS = ("not_a_server_error", "status_code_conformance", "content_type_conformance",
          "response_headers_conformance", "response_schema_conformance", "negative_data_rejection")
EXCLUDED_PATHS = ("/replay",)
# Bodies that run a trial or a fit when valid: only invalid ones in a short run.
EXPENSIVE = ("POST /api/runs", "POST /api/sessions/{session_id}/fit")


@contextlib.contextmanager
def serving(data_dir: Path, log_path: Path) -> Iterator[str]:
    """`paperviz serve` on a loopback port with one simulation slot (tests/net.py's Server: it
    binds the port itself); its URL once it is warm."""
    with Server(data_dir, max_simulations=1, log_path=log_path) as server:
        yield server.url


def fuzz(url: str, work_dir: Path, *, max_examples: int, seconds: float | None = None, seed: int = 0,
         expensive_negative_only: bool = False, phases: tuple[str, ...] = PHASES) -> dict:
    """One schemathesis run against the server at url; its figures (see the module docstring).
    expensive_negative_only: POST /api/runs and the fit get invalid bodies only (no trial runs)."""
    config = work_dir / "schemathesis.toml"
    lines = []
    if expensive_negative_only:
        for name in EXPENSIVE:
            lines += ["[[operations]]", f'include-name = "{name}"', 'generation.mode = "negative"', ""]
    config.write_text("\n".join(lines))
    report = work_dir / "report.json"
    command = [sys.executable, "-m", "schemathesis.cli", "--config-file", str(config), "--no-color", "run",
               url + "/openapi.json", "--phases", ",".join(phases), "--checks", ",".join(CHECKS),
               "--max-examples", str(max_examples), "--seed", str(seed), "--workers", "1",
               "--request-timeout", "120", "--generation-database", "none", "--report", "json",
               "--report-json-path", str(report), "--continue-on-failure", "--suppress-health-check", "all"]
    for path in EXCLUDED_PATHS:
        command += ["--exclude-path", path]
    if seconds is not None:
        command += ["--max-time", str(max(1, int(seconds)))]
    started = time.monotonic()
    done = subprocess.run(command, capture_output=True, text=True, cwd=work_dir)
    figures = figures_of(json.loads(report.read_text()) if report.exists() and report.stat().st_size else {})
    figures.update(wall_s=round(time.monotonic() - started, 1), exit_code=done.returncode,
                   phases=list(phases), max_examples=max_examples)
    if done.returncode != 0:  # the failures' details and curl lines are in schemathesis's own output
        figures["output"] = (done.stdout + done.stderr)[-12000:]
    return figures


def figures_of(report: dict) -> dict:
    """cases, server_errors, schema_violations, failures (per schemathesis code) and failed
    (each kind of failure: its code, title, count and operations) from a schemathesis JSON
    report. ST101 is a 5xx; ST108 a body (or header) its schema rejects, ST109 a JSON body
    that is not JSON."""
    failed = [{"code": f.get("code"), "title": f.get("title"), "count": int(f.get("count", 1)),
               "operations": list(f.get("operations", []))} for f in report.get("failures") or []]
    per_code = Counter()
    for f in failed:
        per_code[f["code"]] += f["count"]
    return {"cases": int((report.get("test_cases") or {}).get("generated", 0)),
            "server_errors": per_code.get("ST101", 0) + per_code.get("ST102", 0),
            "schema_violations": per_code.get("ST108", 0) + per_code.get("ST109", 0),
            "failures": dict(per_code), "failed": failed,
            "errors": len(report.get("errors") or []), "complete": bool(report.get("complete"))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=600.0, help="time budget of the schemathesis run")
    parser.add_argument("--max-examples", type=int, default=100, help="test cases per operation and phase")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix="paperviz-fuzz-"))
    try:
        (work / "data").mkdir()
        with serving(work / "data", work / "server.log") as url:
            figures = fuzz(url, work, max_examples=args.max_examples, seconds=args.seconds, seed=args.seed)
        figures["trials_run"] = len(list((work / "data" / "runs").glob("*.mcap")))  # valid POST /api/runs bodies
    finally:
        shutil.rmtree(work, ignore_errors=True)
    if args.json:
        print(json.dumps(figures))
        return
    print(f"{figures['cases']} cases in {figures['wall_s']} s ({', '.join(figures['phases'])}): "
          f"{figures['server_errors']} server errors, {figures['schema_violations']} schema violations")
    for f in figures["failed"]:
        print(f"  {f['code']} {f['title']} ×{f['count']}: {', '.join(f['operations'])}")
    if figures.get("output"):
        print(figures["output"])


if __name__ == "__main__":
    main()

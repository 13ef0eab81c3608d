"""Trial logs: write, summary and seek speed on a ~100 MB recording, and the trial slowdown when recording.

The recording: one real trial (one-handed A4, vision, seed 0, default RecordOptions) is
recorded, then its messages (every topic, camera images included) are replayed into one
long log with LogWriter, timestamps shifted cycle by cycle (the messages' own `timestamp`
fields too), until the file reaches the wanted size; the outcome is written once, at the
end. MB here always means 10^6 bytes of the output file on disk.

- write: MB of file per wall second spent in LogWriter.write() (dict → JSON → MCAP, zstd
  chunks, what the recorder does) and close(); alongside, the same messages pre-encoded
  through write_raw() into a second file, and the JSON input rate.
- summary: median of `LogReader(p).summary()`, a new reader each time (the file is in the
  page cache: "cold" means a fresh reader, not a cold disk).
- seek: `LogReader(p).at(t)` for every topic at 20 random times (fixed seed), a new reader
  each time as when a replay opens a file at a time, best of 3 per time (the worst single
  attempt is reported too); also with one reader kept open and its chunk cache off (as
  these figures were before the cache, so they stay comparable).
  Baseline, same run: a linear scan from the start of the file to the same time (no
  index), for a few of those times.
- scrub: one reader kept open (its chunk cache at the default 64 MiB), `at(t)` for every
  topic at successive times 20 ms apart (a slider dragged through the trial: 100 seeks
  from each of 5 random starts, the first seek of each run, which finds the cache cold, not
  counted); the same seeks with the cache off (`cache_bytes=0`) for comparison.
- list: `summarize()` of 200 copies of the recorded trial (a new reader each, as a listing
  of hundreds of files does), median of 5 passes; the same for 200 copies written without
  the `paperviz.outcome` record (older logs: the outcome message is read, one chunk).
- record_slowdown: wall time of Trial.run() with recording on over off, runs alternating
  (off, on, off, on, …), medians; "on" includes the recorder's close(). Also given: best
  against best, the CPU-time ratio, and the ratio counting the trial's setup.

    .venv/bin/python bench/log.py           # readable lines
    .venv/bin/python bench/log.py --json    # the same, then one JSON object as the last line
    .venv/bin/python bench/log.py --mb 20   # a quicker run on a 20 MB file
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from mcap.reader import NonSeekingReader

from paperviz.log.reader import LogReader
from paperviz.log.recorder import RecordOptions
from paperviz.log.sessions import summarize
from paperviz.log.schema import time_of
from paperviz.log.writer import CHUNK_BYTES, LogWriter
from paperviz.sim.config import TrialConfig
from paperviz.recording import record_trial
from paperviz.sim.trial import Trial

MB = 1_000_000  # bytes of the output file
TARGET_SUMMARY_MS = 200.0
TARGET_SEEK_MS = 50.0
TARGET_SLOWDOWN = 1.20
SEEK_TIMES = 20
SEEK_SEED = 0
SEEK_REPEATS = 3
SUMMARY_REPEATS = 7
SCRUB_STEP_S = 0.02
SCRUB_SEEKS = 100
SCRUB_RUNS = 5
LIST_FILES = 200
LIST_REPEATS = 5
TARGET_LIST_MS = 500.0
CONFIG = TrialConfig("one-handed", "vision", "A4", seed=0)
BASELINE_NOTE = "linear scan from the start of the file to the same time (mcap NonSeekingReader, no index)"


def progress(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def restamp(obj, stamp: dict):
    """obj with every `timestamp` field (at any depth) replaced by stamp."""
    if isinstance(obj, dict):
        return {k: stamp if k == "timestamp" else restamp(v, stamp) for k, v in obj.items()}
    if isinstance(obj, list):
        return [restamp(x, stamp) for x in obj]
    return obj


def shifted(topic: str, data: dict, ns: int, offset_ns: int) -> dict:
    out = restamp(data, time_of(ns))
    if topic == "/trial/trigger":
        out["time_s"] = data["time_s"] + offset_ns / 1e9
    return out


def build_log(template: Path, path: Path, raw_path: Path, target_mb: float) -> dict:
    """Replay template's messages into path (write) and raw_path (write_raw) until path
    holds target_mb; the seconds spent in the writers only."""
    source = LogReader(template)
    summary = source.summary()
    messages = [(m.topic, m.time_ns, m.data) for m in source.messages()]
    outcome = next((m for m in messages if m[0] == "/trial/outcome"), None)
    messages = [m for m in messages if m[0] != "/trial/outcome"]
    period_ns = summary.end_ns + int(round(1e9 / CONFIG.fps))
    metadata = {k: v for k, v in summary.metadata.items()
                if k not in ("format_version", "software_version", "source") and not k.startswith("paperviz.outcome.")}
    metadata["note"] = "bench/log.py: one trial replayed back to back"
    writer, raw = LogWriter(path, metadata), LogWriter(raw_path, metadata)
    write_s = raw_s = 0.0
    cycles = 0
    clock = time.perf_counter
    while os.path.getsize(writer.partial) < target_mb * MB:
        offset = cycles * period_ns
        for topic, ns, data in messages:
            t = ns + offset
            msg = shifted(topic, data, t, offset)
            t0 = clock()
            writer.write(topic, t, msg)
            write_s += clock() - t0
            encoded = json.dumps(msg, separators=(",", ":")).encode()
            t0 = clock()
            raw.write_raw(topic, t, encoded)
            raw_s += clock() - t0
        cycles += 1
        if cycles % 10 == 0:
            progress(f"  … {os.path.getsize(writer.partial) / MB:.0f} MB, {cycles} cycles")
    if outcome is not None:
        end = (cycles - 1) * period_ns + outcome[1]
        writer.write(outcome[0], end, outcome[2])
        raw.write_raw(outcome[0], end, json.dumps(outcome[2], separators=(",", ":")).encode())
    t0 = clock()
    writer.close()
    write_s += clock() - t0
    t0 = clock()
    raw.close()
    raw_s += clock() - t0
    return {"write_s": write_s, "raw_s": raw_s, "cycles": cycles, "messages": writer.messages,
            "json_bytes": writer.bytes_in, "size": path.stat().st_size, "raw_size": raw_path.stat().st_size}


def linear_scan(path: Path, time_ns: int) -> dict[str, int]:
    """The latest message per topic at or before time_ns, reading the file from its start."""
    latest: dict[str, int] = {}
    with open(path, "rb") as f:
        for _schema, channel, message in NonSeekingReader(f).iter_messages(log_time_order=False):
            if message.log_time > time_ns:
                break  # LogWriter writes in time order
            latest[channel.topic] = message.log_time
    return latest


def without_outcome_record(src: Path, dst: Path) -> None:
    """src as written before the paperviz.outcome record existed (every other record kept)."""
    from mcap.reader import make_reader
    from mcap.writer import CompressionType, Writer

    with open(src, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        metadata = [m for m in reader.iter_metadata() if m.name != "paperviz.outcome"]
        messages = [(c, m) for _, c, m in reader.iter_messages(log_time_order=False)]
    with open(dst, "wb") as out:
        w = Writer(out, chunk_size=CHUNK_BYTES, compression=CompressionType.ZSTD)
        w.start()
        for md in metadata:
            w.add_metadata(md.name, md.metadata)
        ids = {}
        for cid, c in sorted(summary.channels.items()):
            sch = summary.schemas[c.schema_id]
            schema = w.register_schema(sch.name, sch.encoding, sch.data)
            ids[cid] = w.register_channel(c.topic, c.message_encoding, schema)
        for c, m in messages:
            w.add_message(ids[c.id], m.log_time, m.data, m.publish_time, m.sequence)
        w.finish()


def time_listing(template: Path, folder: Path) -> dict:
    """Seconds to summarize LIST_FILES copies of template, with and without the outcome record."""
    out = {}
    old = folder / "old-format.mcap"
    without_outcome_record(template, old)
    for label, source in (("record", template), ("fallback", old)):
        sub = folder / f"list-{label}"
        sub.mkdir()
        paths = [sub / f"{i:03d}.mcap" for i in range(LIST_FILES)]
        for p in paths:
            p.write_bytes(source.read_bytes())
        runs = []
        for _ in range(LIST_REPEATS):
            t0 = time.perf_counter()
            listed = [summarize(p) for p in paths]
            runs.append(time.perf_counter() - t0)
        assert all(s.outcome_from == ("metadata" if label == "record" else "message") for s in listed)
        out[label] = runs
    return out


def time_scrub(path: Path, start_ns: int, end_ns: int, cache: bool) -> tuple[list[float], int]:
    """Per-seek seconds of successive at() 20 ms apart (see the module docstring), and the
    chunks read by the timed seeks."""
    reader = LogReader(path) if cache else LogReader(path, cache_bytes=0)
    reader.summary()
    rng = np.random.default_rng(SEEK_SEED + 1)
    span = SCRUB_STEP_S * SCRUB_SEEKS
    seeks, chunks = [], 0
    for start in rng.uniform(start_ns / 1e9, end_ns / 1e9 - span, SCRUB_RUNS):
        reader.at(float(start))  # the click on the slider: the cache is cold here
        before = reader.chunks_read
        for k in range(1, SCRUB_SEEKS + 1):
            t0 = time.perf_counter()
            reader.at(float(start + k * SCRUB_STEP_S))
            seeks.append(time.perf_counter() - t0)
        chunks += reader.chunks_read - before
    return seeks, chunks


def ms(seconds: float) -> float:
    return round(seconds * 1e3, 2)


def time_trials(repeats: int, folder: Path) -> dict:
    """Trial.run() wall (and CPU) seconds without and with recording, alternating."""
    out: dict[str, list[float]] = {k: [] for k in ("off_s", "on_s", "off_cpu_s", "on_cpu_s", "off_with_setup_s",
                                                    "on_with_setup_s")}
    for i in range(repeats):
        for label, record in (("off", None), ("on", folder / f"trial-{i}.mcap")):
            t0 = time.perf_counter()
            trial = Trial(CONFIG)
            t1, c1 = time.perf_counter(), time.process_time()
            record_trial(trial, record)  # with a record: includes the recorder's finish() and close()
            t2, c2 = time.perf_counter(), time.process_time()
            out[f"{label}_s"].append(t2 - t1)
            out[f"{label}_cpu_s"].append(c2 - c1)
            out[f"{label}_with_setup_s"].append(t2 - t0)
        progress(f"  trial {i + 1}/{repeats}: off {out['off_s'][-1]:.2f} s, on {out['on_s'][-1]:.2f} s")
    return out | {"trial_file_mb": (folder / "trial-0.mcap").stat().st_size / MB}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    parser.add_argument("--mb", type=float, default=100.0, help="size of the long recording, 10^6 bytes (default 100)")
    parser.add_argument("--repeats", type=int, default=5, help="trials with recording off and on, each (default 5)")
    parser.add_argument("--scans", type=int, default=5, help="seek times also timed by a linear scan (default 5)")
    args = parser.parse_args()

    with tempfile.TemporaryDirectory(prefix="paperviz-bench-log-") as tmp:
        folder = Path(tmp)
        progress("recording one trial (and compiling) …")
        template = folder / "template.mcap"
        record_trial(Trial(CONFIG), template, RecordOptions())

        progress(f"listing: summaries of {LIST_FILES} copies of the trial's log …")
        listing = time_listing(template, folder)

        progress(f"record slowdown: {args.repeats} trials off and on, alternating …")
        trials = time_trials(args.repeats, folder)

        progress(f"writing a {args.mb:.0f} MB log …")
        path, raw_path = folder / "long.mcap", folder / "long-raw.mcap"
        built = build_log(template, path, raw_path, args.mb)
        raw_path.unlink()

        progress("summary and seeks …")
        summary_s = []
        for _ in range(SUMMARY_REPEATS):
            t0 = time.perf_counter()
            summary = LogReader(path).summary()
            summary_s.append(time.perf_counter() - t0)
        topics = [t.name for t in summary.topics if t.messages]
        rng = np.random.default_rng(SEEK_SEED)
        times = rng.uniform(summary.start_ns / 1e9, summary.end_ns / 1e9, SEEK_TIMES)
        # Each time is sought SEEK_REPEATS times and its best kept, so that another process
        # taking the core for a moment does not count as a slow seek; rounds go through all
        # 20 times in turn. The worst single attempt is reported too.
        attempts, warm, found = [], [], []
        kept = LogReader(path, cache_bytes=0)  # the file kept open, no chunk kept: the cache is the scrub figures'
        kept.summary()
        for _ in range(SEEK_REPEATS):
            cold_round, warm_round = [], []
            for t in times:
                t0 = time.perf_counter()
                state = LogReader(path).at(float(t))
                cold_round.append(time.perf_counter() - t0)
                found.append(len(state))
                t0 = time.perf_counter()
                kept.at(float(t))
                warm_round.append(time.perf_counter() - t0)
            attempts.append(cold_round)
            warm.append(warm_round)
        seek_s = np.min(attempts, axis=0).tolist()
        warm_s = np.min(warm, axis=0).tolist()
        worst_attempt_s = float(np.max(attempts))
        scan_s = []
        for t in times[: args.scans]:
            t_ns = int(round(t * 1e9))
            t0 = time.perf_counter()
            latest = linear_scan(path, t_ns)
            scan_s.append(time.perf_counter() - t0)
            same = LogReader(path).at(float(t))
            assert {k: m.time_ns for k, m in same.items()} == latest, "seek and scan disagree"
        progress("scrubbing 20 ms apart, with the cache and without …")
        scrub_s, scrub_chunks = time_scrub(path, summary.start_ns, summary.end_ns, cache=True)
        scrub_cold_s, scrub_cold_chunks = time_scrub(path, summary.start_ns, summary.end_ns, cache=False)
        file_mb = built["size"] / MB

    off, on = statistics.median(trials["off_s"]), statistics.median(trials["on_s"])
    out = {
        "write_mb_s": round(file_mb / built["write_s"], 2),
        "summary_ms": ms(statistics.median(summary_s)),
        "seek_ms_median": ms(statistics.median(seek_s)),
        "seek_ms_max": ms(max(seek_s)),
        "record_slowdown": round(on / off, 3),
        "file_mb": round(file_mb, 1),
        "messages": built["messages"],
        "duration_s": round(summary.duration_s, 1),
        "chunk_bytes": CHUNK_BYTES,
        "write_s": round(built["write_s"], 2),
        "write_json_mb_s": round(built["json_bytes"] / MB / built["write_s"], 2),
        "write_raw_mb_s": round(built["raw_size"] / MB / built["raw_s"], 2),
        "write_msgs_s": round(built["messages"] / built["write_s"]),
        "compression": round(built["json_bytes"] / built["size"], 2),
        "summary_ms_max": ms(max(summary_s)),
        "seek_topics": len(topics),
        "seek_topics_found_min": min(found),
        "seek_ms_worst_attempt": ms(worst_attempt_s),
        "seek_repeats": SEEK_REPEATS,
        "seek_warm_ms_median": ms(statistics.median(warm_s)),
        "seek_warm_ms_max": ms(max(warm_s)),
        "baseline_scan_ms": ms(statistics.median(scan_s)),
        "baseline_scan_ms_max": ms(max(scan_s)),
        "baseline_seek_ms": ms(statistics.median(seek_s[: args.scans])),
        "baseline": BASELINE_NOTE,
        "scrub_ms_median": ms(statistics.median(scrub_s)),
        "scrub_ms_max": ms(max(scrub_s)),
        "scrub_ms_p95": ms(float(np.percentile(scrub_s, 95))),
        "scrub_chunks_per_seek": round(scrub_chunks / len(scrub_s), 3),
        "scrub_nocache_ms_median": ms(statistics.median(scrub_cold_s)),
        "scrub_nocache_ms_max": ms(max(scrub_cold_s)),
        "scrub_nocache_chunks_per_seek": round(scrub_cold_chunks / len(scrub_cold_s), 3),
        "scrub_seeks": len(scrub_s),
        "scrub_step_s": SCRUB_STEP_S,
        "list_ms": ms(statistics.median(listing["record"])),
        "list_ms_max": ms(max(listing["record"])),
        "list_fallback_ms": ms(statistics.median(listing["fallback"])),
        "list_files": LIST_FILES,
        "trial": f"{CONFIG.scenario} {CONFIG.paper} {CONFIG.trigger}, seed {CONFIG.seed}",
        "trial_off_s": round(off, 3),
        "trial_on_s": round(on, 3),
        "trial_runs": args.repeats,
        "trial_file_mb": round(trials["trial_file_mb"], 2),
        "record_slowdown_best": round(min(trials["on_s"]) / min(trials["off_s"]), 3),
        "record_slowdown_cpu": round(statistics.median(trials["on_cpu_s"]) / statistics.median(trials["off_cpu_s"]), 3),
        "record_slowdown_with_setup": round(statistics.median(trials["on_with_setup_s"])
                                            / statistics.median(trials["off_with_setup_s"]), 3),
        "mb": "10^6 bytes of the output file",
        "targets": {"summary_ms": TARGET_SUMMARY_MS, "seek_ms": TARGET_SEEK_MS, "record_slowdown": TARGET_SLOWDOWN,
                    "list_ms": TARGET_LIST_MS},
    }

    def mark(ok: bool) -> str:
        return "ok" if ok else "OVER TARGET"

    print(f"log of {out['file_mb']:.1f} MB (MB = 10^6 bytes of file): {out['messages']} messages, "
          f"{out['duration_s']:.0f} s of trial time, one-handed A4 trial replayed {built['cycles']} times")
    print(f"  write  (write(): dict → JSON → zstd MCAP)  : {out['write_mb_s']:7.1f} MB/s of file  "
          f"({out['write_json_mb_s']:.1f} MB/s of JSON in, {out['write_msgs_s']} msg/s, "
          f"{out['compression']:.1f}× compression)")
    print(f"  write  (write_raw(): JSON bytes given)      : {out['write_raw_mb_s']:7.1f} MB/s of file")
    print(f"  summary, new reader                         : {out['summary_ms']:7.1f} ms median, "
          f"{out['summary_ms_max']:.1f} max  (target < {TARGET_SUMMARY_MS:.0f} ms) "
          f"{mark(out['summary_ms'] < TARGET_SUMMARY_MS)}")
    print(f"  seek, every topic, new reader               : {out['seek_ms_median']:7.1f} ms median, "
          f"{out['seek_ms_max']:.1f} max over {SEEK_TIMES} times, {out['seek_topics']} topics  "
          f"(target < {TARGET_SEEK_MS:.0f} ms) {mark(out['seek_ms_max'] < TARGET_SEEK_MS)}; "
          f"best of {SEEK_REPEATS} per time, worst single attempt {out['seek_ms_worst_attempt']:.1f} ms")
    print(f"  seek, one reader kept open, no cache        : {out['seek_warm_ms_median']:7.1f} ms median, "
          f"{out['seek_warm_ms_max']:.1f} max")
    print(f"  scrub, 20 ms steps, chunk cache             : {out['scrub_ms_median']:7.2f} ms median, "
          f"{out['scrub_ms_p95']:.2f} p95, {out['scrub_ms_max']:.1f} max over {out['scrub_seeks']} seeks "
          f"({out['scrub_chunks_per_seek']:.2f} chunks read a seek)")
    print(f"  scrub, 20 ms steps, no cache                : {out['scrub_nocache_ms_median']:7.2f} ms median, "
          f"{out['scrub_nocache_ms_max']:.1f} max ({out['scrub_nocache_chunks_per_seek']:.2f} chunks read a seek)")
    print(f"  list: summarize() {LIST_FILES} trial logs            : {out['list_ms']:7.1f} ms  "
          f"(target < {TARGET_LIST_MS:.0f} ms) {mark(out['list_ms'] < TARGET_LIST_MS)}; "
          f"{out['list_fallback_ms']:.1f} ms without the outcome record (older logs)")
    print(f"  baseline: linear scan to the same time      : {out['baseline_scan_ms']:7.1f} ms median, "
          f"{out['baseline_scan_ms_max']:.1f} max over {args.scans} times (seek: {out['baseline_seek_ms']:.1f} ms)")
    print(f"  trial {out['trial']}: {off:.2f} s off, {on:.2f} s recording ({out['trial_file_mb']:.2f} MB), "
          f"medians of {args.repeats}")
    print(f"  record slowdown                             : {out['record_slowdown']:7.3f}×  "
          f"(target ≤ {TARGET_SLOWDOWN:.2f}) {mark(out['record_slowdown'] <= TARGET_SLOWDOWN)}; "
          f"{out['record_slowdown_best']:.3f}× best against best, {out['record_slowdown_cpu']:.3f}× in CPU time, "
          f"{out['record_slowdown_with_setup']:.3f}× counting the trial's setup")
    if args.json:
        print(json.dumps(out))


if __name__ == "__main__":
    main()

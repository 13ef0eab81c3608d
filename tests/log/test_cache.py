"""Scrubbing a log: a reader keeps the chunks it has decompressed, so seeks near one another
reuse them — the same answers as a reader without a cache, every check still made once."""

from __future__ import annotations

import threading

import numpy as np
import pytest
from mcap.reader import make_reader

import paperviz.log.records as records_module
from paperviz.errors import InvalidParameter
from paperviz.log.errors import LogError
from paperviz.log.reader import DEFAULT_CACHE_BYTES, LogReader
from paperviz.sim.config import TrialConfig
from paperviz.recording import record_trial
from paperviz.sim.run import make_trial


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """A short real trial (open loop, ≈2.6 s, several chunks): (path, result)."""
    path = tmp_path_factory.mktemp("cache") / "trial.mcap"
    result = record_trial(make_trial(TrialConfig("one-handed", "open-loop", "A4")), path)
    return path, result


@pytest.fixture
def decompressions(monkeypatch):
    """Byte offsets of every chunk decompressed while the test runs."""
    seen: list[int] = []
    real = records_module.decompress_chunk
    monkeypatch.setattr(records_module, "decompress_chunk", lambda c, at: seen.append(at) or real(c, at))
    return seen


def chunk_indexes(path) -> list:
    """The file's chunk indexes, as the mcap library reads them, in time order."""
    with open(path, "rb") as f:
        return sorted(make_reader(f).get_summary().chunk_indexes, key=lambda c: c.message_start_time)


def state(found: dict) -> dict:
    return {k: (m.time_ns, m.raw) for k, m in found.items()}


def test_scrubbing_20_ms_apart_decompresses_each_chunk_once(recording, decompressions):
    path, result = recording
    reader = LogReader(path)
    chunks = len(chunk_indexes(path))
    assert chunks >= 4
    times = np.arange(0.0, result.sim_s, 0.02)
    for t in times:  # a user dragging the slider from start to end …
        reader.at(float(t))
    first_pass = reader.chunks_read
    assert first_pass == len(decompressions) <= chunks  # … decompresses every chunk at most once
    for t in times[::-1]:  # and back: all from the cache
        reader.at(float(t))
    assert reader.chunks_read == first_pass and len(decompressions) == first_pass
    assert reader.cache_hits > len(times)
    assert 0 < reader.cached_bytes <= DEFAULT_CACHE_BYTES


def test_the_cache_gives_the_same_answers_as_no_cache(recording):
    path, result = recording
    cached, plain = LogReader(path), LogReader(path, cache_bytes=0)
    rng = np.random.default_rng(11)
    for t in list(rng.uniform(0.0, result.sim_s, 12)) + [0.0, result.sim_s]:
        t = float(t)
        assert state(cached.at(t)) == state(plain.at(t)), t
        a, b = sorted(rng.uniform(0.0, result.sim_s, 2))
        assert list(cached.messages(None, float(a), float(b))) == list(plain.messages(None, float(a), float(b)))
    assert plain.cached_bytes == 0 and plain.cache_hits == 0
    assert list(cached.messages()) == list(plain.messages())


def test_no_cache_decompresses_on_every_seek(recording, decompressions):
    path, _ = recording
    reader = LogReader(path, cache_bytes=0)
    reader.at(1.3, ["/sheet/state"])
    one = reader.chunks_read
    for _ in range(2):
        reader.at(1.3, ["/sheet/state"])
    assert reader.chunks_read == len(decompressions) == 3 * one >= 3


def test_the_cache_stays_within_its_bytes_and_drops_the_least_recently_used(recording, decompressions):
    path, result = recording
    reader = LogReader(path)
    sizes = sorted(c.uncompressed_size for c in chunk_indexes(path))
    reader.cache_bytes = sizes[-1] + sizes[-2] - 1  # room for one chunk of any size, never for the two largest
    for t in np.arange(0.0, result.sim_s, 0.05):
        reader.at(float(t))
        assert reader.cached_bytes <= reader.cache_bytes
    read = reader.chunks_read
    reader.at(0.1)  # the first chunk was dropped long ago: read again
    assert reader.chunks_read == read + 1
    reader.at(0.1)
    assert reader.chunks_read == read + 1  # and now it is kept
    reader.cache_bytes = 0  # shrinking the cache drops what no longer fits
    assert reader.cached_bytes == 0
    reader.at(0.1)
    assert reader.chunks_read == read + 2


def test_a_damaged_chunk_is_refused_on_every_read_and_never_kept(recording, tmp_path):
    path, _ = recording
    victim = chunk_indexes(path)[2]
    data = bytearray(path.read_bytes())
    data[victim.chunk_start_offset + victim.chunk_length // 2] ^= 0xFF
    damaged = tmp_path / "damaged.mcap"
    damaged.write_bytes(bytes(data))
    reader = LogReader(damaged)
    t = (victim.message_start_time + victim.message_end_time) / 2e9
    for _ in range(2):
        with pytest.raises(LogError, match=f"chunk at byte {victim.chunk_start_offset}"):
            reader.at(t)
    assert reader.chunks_read >= 2  # the CRC check ran again: nothing damaged was kept
    before = reader.at(victim.message_start_time / 1e9 - 0.01)  # the rest still reads
    assert before and all(m.time_ns < victim.message_start_time for m in before.values())


def test_a_scanned_file_is_read_once_and_then_served_from_the_cache(recording, tmp_path, decompressions):
    path, result = recording
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) * 3 // 4])  # no summary: scanned
    reader = LogReader(cut)
    s = reader.summary()
    assert s.recovered and not s.indexed
    scanned = len(decompressions)
    assert reader.chunks_read == scanned > 0
    everything = list(reader.messages())
    assert len(everything) == s.messages
    for t in np.arange(0.0, s.duration_s, 0.1):
        assert state(reader.at(float(t))) == state(LogReader(path).at(float(t))), t  # the same as the whole file
    assert reader.chunks_read == scanned  # nothing decompressed again
    assert len(decompressions) > scanned  # (the whole file's reader did decompress)


def test_one_reader_serves_several_threads(recording):
    path, result = recording
    reader = LogReader(path, cache_bytes=1 << 20)  # small: threads evict each other's chunks
    plain = LogReader(path, cache_bytes=0)
    times = [float(t) for t in np.random.default_rng(5).uniform(0.0, result.sim_s, 40)]
    want = {t: state(plain.at(t)) for t in times}
    errors: list[str] = []

    def work(k: int) -> None:
        for t in times[k::4] + times:
            if state(reader.at(t)) != want[t]:
                errors.append(f"thread {k} at {t}")

    threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert errors == []
    assert reader.cached_bytes <= reader.cache_bytes


@pytest.mark.parametrize("bad", [-1, 1.5, "64M", True, None])
def test_a_cache_size_that_is_not_bytes_is_refused(recording, bad):
    path, _ = recording
    with pytest.raises(InvalidParameter, match="cache_bytes"):
        LogReader(path, cache_bytes=bad)
    reader = LogReader(path)
    with pytest.raises(InvalidParameter, match="cache_bytes"):
        reader.cache_bytes = bad

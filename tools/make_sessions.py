"""Regenerate the sample recordings in sessions/: four simulated trials, each under 3 MB.

    .venv/bin/python tools/make_sessions.py                # into sessions/
    .venv/bin/python tools/make_sessions.py --out /tmp/s   # somewhere else

The trials are deterministic (fixed configs and seeds) and the recorder writes no
wall-clock figure (the outcome message has sim_s and frames, not wall_s or rtf), so a
rerun on the same machine gives byte-identical files.

The open-loop failure: on nominal A4 the fixed timing is tuned to succeed, and on A4 it
keeps succeeding across the experiment's ranges and beyond (stiffness ×0.5–2.2, grip
offset −1.1 to +1.0 cm, camera noise σ 8); past them (stiffness ≤ ×0.48, offset +1.05 cm
or −1.2 cm) both modes crease. No A4 draw was found where fixed timing fails and vision
succeeds. The sample is A4 gripped by its short edge (the experiment's other orientation,
a quarter of its draws): fixed timing ends in D (`wrong-final-shape`); vision fails on it
too (`marker-lost`).
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from paperviz.log.recorder import RecordOptions
from paperviz.sim.config import TrialConfig
from paperviz.recording import record_trial
from paperviz.sim.trial import Trial

REPO = Path(__file__).resolve().parents[1]
MAX_BYTES = 3_000_000  # each file under 3 MB (10^6 bytes)
# The same options for every file, spelled out so a change of the defaults does not change
# the samples: camera images at 50 fps, half size (400×300), JPEG q80; sheet and joints at 100 Hz.
OPTIONS = RecordOptions(image_fps=50.0, image_scale=0.5, image_format="jpeg", jpeg_quality=80, state_hz=100.0)


@dataclass(frozen=True)
class Session:
    name: str
    config: TrialConfig
    success: bool  # the outcome the file is meant to show
    shows: str


SESSIONS = (
    Session("two-handed-A4-vision", TrialConfig("two-handed", "vision", "A4", seed=0), True,
            "two hands, the seed paper's D→B→C→A, switched by the camera"),
    Session("one-handed-A4-vision", TrialConfig("one-handed", "vision", "A4", seed=0), True,
            "one hand swings the sheet down; the camera sees β straighten and triggers the push (D→C→E→A)"),
    Session("one-handed-A4-open-loop",
            TrialConfig("one-handed", "open-loop", "A4", seed=0, orientation="short"), False,
            "fixed timing on A4 gripped by its short edge: the sheet ends in D (wrong-final-shape)"),
    Session("one-handed-A5-vision", TrialConfig("one-handed", "vision", "A5", seed=0), True,
            "the one-handed swing on a smaller sheet, the camera moved out in proportion"),
)


def make(session: Session, folder: Path) -> tuple[Path, object]:
    path = folder / f"{session.name}.mcap"
    result = record_trial(Trial(session.config), path, OPTIONS)
    return path, result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=REPO / "sessions", help="folder to write into (default sessions/)")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)

    problems = []
    for k, s in enumerate(SESSIONS, 1):
        c = s.config
        print(f"[{k}/{len(SESSIONS)}] {s.name}: {c.scenario} {c.paper} {c.trigger} …", flush=True)
        t0 = time.perf_counter()
        path, r = make(s, args.out)
        size = path.stat().st_size
        outcome = "success" if r.success else f"failure ({r.failure})"
        print(f"      {outcome}, shapes {'→'.join(r.shape_sequence)}, {size / 1e6:.2f} MB, "
              f"{time.perf_counter() - t0:.1f} s → {path}", flush=True)
        if r.success != s.success:
            problems.append(f"{s.name}: expected {'success' if s.success else 'a failure'}, got {outcome}")
        if size >= MAX_BYTES:
            problems.append(f"{s.name}: {size / 1e6:.2f} MB, over the {MAX_BYTES / 1e6:.0f} MB limit")
    for p in problems:
        print(f"UNEXPECTED: {p}", file=sys.stderr)
    if problems:
        sys.exit(1)


if __name__ == "__main__":
    main()

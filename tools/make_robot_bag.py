"""Write a synthetic robot recording: a simulated trial as a robot's ROS 2 bag (rosbag2 MCAP).

    .venv/bin/python tools/make_robot_bag.py                       # sessions/robot-one-handed-A4-synthetic.mcap
    .venv/bin/python tools/make_robot_bag.py --out /tmp/robot.mcap # somewhere else

No robot recording of this task exists in public, so this makes one from the simulator
and says so in the file itself. The trial is one-handed, vision trigger, A4, seed 0
(`Trial(TrialConfig("one-handed", "vision", "A4"))`); what a robot would have recorded of
it is written as a rosbag2 MCAP (profile `ros2`, CDR messages, `ros2msg` schemas):

| topic | type | rate | what |
|---|---|---|---|
| `/joint_states` | `sensor_msgs/msg/JointState` | 1 kHz, the whole trial (2 ms → end) | the hand's 7 joints under the driver's names (JOINT_MAP) |
| `/camera/image/compressed` | `sensor_msgs/msg/CompressedImage` | 500 fps, CAMERA_WINDOW_S only | 800×600 mono JPEG, `format` "mono8; jpeg compressed mono8" |
| `/camera/camera_info` | `sensor_msgs/msg/CameraInfo` | with each image | the pinhole intrinsics the frames were rendered with |

Joints. The physics steps at 1 ms, but a trial yields its state only at camera frames
(every 2 ms): the samples between two frames are **linearly interpolated** (position,
velocity and effort), not held, so the 1 kHz stream has no 2 ms staircase. The driver
then quantises as a servo bus would: position to a 17-bit encoder (2π/2¹⁷ rad ≈ 48 µrad),
velocity to 0.01 rad/s, effort to 1 mN·m. Units are the SI ones paperviz uses (rad, rad/s,
N·m); only the names differ (JOINT_MAP, also stored in the bag's metadata). The servo loop
is real-time: its stamps jitter by ~2 µs.

Camera. Each frame is the trial's own rendered frame (the one its vision saw), then what a
high-speed camera adds: a per-frame exposure (gain) variation of σ 0.8 %, sensor noise
(read noise σ 1.5 grey levels plus shot noise, variance 0.02 per grey level of signal),
8-bit quantisation, and JPEG at quality 60 (Huffman-optimised). Stamps are the nominal
frame instant plus N(0, 20 µs) of timing jitter; 4 frames are dropped (no message: the
stamps show a 4 ms gap). Frames stay 800×600, the size the vision calibration expects.

Why the camera covers only CAMERA_WINDOW_S (1.1–1.8 s): the file must stay under 3 MB
(sessions/ holds small samples). A noisy 800×600 JPEG costs ~6 KB even at quality 60 (the
noise survives into the high frequencies; the flat background alone costs ~3 KB), so the
whole 2.6 s trial at 500 fps would take ~8 MB and 1.0–2.0 s ~3 MB. 1.1–1.8 s keeps the
end of the stop, the whole swing-down, the straightening the trigger watches (≈ 1.39 s),
the push and the first 0.3 s of the return: ~2.1 MB of images. Quality 60 rather than
lower: at 50 the tracker loses the dots for good after the fast swing in some noise
draws. A camera that starts mid-motion is something a real recording does too: the
importer (paperviz.log.ros2) finds the dots in the first frame itself.

Times. Header stamps are ROS time: trial t = 0 is TRIAL_START_NS (2024-05-14 09:26:41.5
UTC). Log times (rosbag2's receive time) come after the stamps by a transport latency:
~0.1 ms for joint states, ~0.5–0.7 ms for images (encode + transport); publish times lie
between. Messages are written in log-time order, as rosbag2 writes them.

Label. An MCAP metadata record named `paperviz.synthetic` says what this is: `synthetic`
"true", `made_by` "tools/make_robot_bag.py", `from` the trial config (JSON), `scenario`,
`paper`, `trial_start_ns`, `joint_map` (JSON, bag name → paperviz name), `camera` (JSON:
the window, rate, quality, drops and the noise figures) and `note`. paperviz's
`convert_for_replay` reads it to calibrate the vision and carries the label into the log.

Deterministic: the trial is seeded and every random draw comes from SeedSequence(SEED)
streams, the writer stores no wall-clock time, so a rerun gives the same bytes (on the same
machine: other numpy, numba or OpenCV builds may round or encode differently).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import cv2
import numpy as np
from mcap.writer import CompressionType
from mcap_ros2.writer import Writer

from paperviz import __version__
from paperviz.sim.config import TrialConfig
from paperviz.sim.result import TrialResult
from paperviz.sim.trial import Trial

REPO = Path(__file__).resolve().parents[1]
OUT = REPO / "sessions" / "robot-one-handed-A4-synthetic.mcap"
MAX_BYTES = 3_000_000  # under 3 MB (10^6 bytes), like every file in sessions/
CONFIG = TrialConfig("one-handed", "vision", "A4", seed=0)
SEED = 0  # the recording's own randomness (noise, jitter, drops), apart from the trial's seed
TRIAL_START_NS = 1_715_678_801_500_000_000  # ROS time of trial t = 0: 2024-05-14 09:26:41.5 UTC
METADATA_NAME = "paperviz.synthetic"

JOINTS_TOPIC = "/joint_states"
IMAGE_TOPIC = "/camera/image/compressed"
INFO_TOPIC = "/camera/camera_info"
CAMERA_FRAME = "camera_optical_frame"

# The driver's joint names → paperviz's (paperviz.sim.frames JointSample names). The fingers are
# numbered first/middle/third in paperviz; a hand driver calls them index/middle/ring, with
# joint 0 the knuckle (MCP) and joint 1 the middle joint (PIP); the arm swings the hand about x.
JOINT_MAP = {
    "arm_pitch_joint": "arm",
    "index_mcp_joint": "first/0",
    "index_pip_joint": "first/1",
    "middle_mcp_joint": "middle/0",
    "middle_pip_joint": "middle/1",
    "ring_mcp_joint": "third/0",
    "ring_pip_joint": "third/1",
}


@dataclass(frozen=True)
class Recording:
    """How the robot records: rates, quantisation, timing and the camera's imperfections."""

    joint_rate_hz: float = 1000.0
    encoder_bits: int = 17  # counts per revolution = 2^bits
    velocity_lsb: float = 0.01  # rad/s
    effort_lsb: float = 0.001  # N·m
    servo_jitter_s: float = 2e-6
    joint_latency_s: tuple[float, float] = (90e-6, 40e-6)  # fixed + exponential mean
    camera_window_s: tuple[float, float] = (1.1, 1.8)  # frames whose trial time is in [start, end]
    camera_jitter_s: float = 20e-6
    dropped_frames: int = 4
    image_encode_s: tuple[float, float] = (350e-6, 50e-6)  # stamp → publish: fixed + exponential mean
    image_transport_s: tuple[float, float] = (150e-6, 60e-6)  # publish → log
    exposure_sigma: float = 0.008  # relative gain variation frame to frame
    read_noise: float = 1.5  # grey levels
    shot_noise_gain: float = 0.02  # noise variance per grey level of signal
    jpeg_quality: int = 60

    def to_dict(self) -> dict:
        return asdict(self)


RECORDING = Recording()

# The ROS 2 message definitions as rosbag2 stores them: the type, then each nested type.
_SEP = "=" * 80 + "\n"
_HEADER = (_SEP + "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"
           + _SEP + "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n")
MSG_DEFINITIONS = {
    "sensor_msgs/msg/JointState": ("std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\n"
                                   "float64[] effort\n" + _HEADER),
    "sensor_msgs/msg/CompressedImage": "std_msgs/Header header\nstring format\nuint8[] data\n" + _HEADER,
    "sensor_msgs/msg/CameraInfo": (
        "std_msgs/Header header\nuint32 height\nuint32 width\nstring distortion_model\nfloat64[] d\nfloat64[9] k\n"
        "float64[9] r\nfloat64[12] p\nuint32 binning_x\nuint32 binning_y\nsensor_msgs/RegionOfInterest roi\n"
        + _HEADER + _SEP + "MSG: sensor_msgs/RegionOfInterest\nuint32 x_offset\nuint32 y_offset\nuint32 height\n"
        "uint32 width\nbool do_rectify\n"),
}


@dataclass(frozen=True)
class Made:
    """What make() wrote: the file, its size, the counts, the dropped frames' trial times
    (s) and the simulated trial's result (its trigger_times are the reference)."""

    path: Path
    size_bytes: int
    joint_messages: int
    image_messages: int
    dropped_s: tuple[float, ...]
    result: TrialResult


def make(out: Path = OUT, config: TrialConfig = CONFIG, recording: Recording = RECORDING, seed: int = SEED) -> Made:
    """Run the trial and write its robot bag to out (overwritten)."""
    streams = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(4)]
    joint_rng, stamp_rng, noise_rng, drop_rng = streams
    trial = Trial(config)
    camera = trial.setup.camera
    start, end = recording.camera_window_s
    times, position, velocity, effort, frames = [], [], [], [], []
    names: tuple[str, ...] = ()
    for f in trial.frames():
        times.append(f.time_s)
        position.append(f.joints.position.copy())
        velocity.append(f.joints.velocity.copy())
        effort.append(f.joints.effort.copy())
        names = f.joints.names
        if f.camera and f.frame is not None and start - 1e-9 <= f.time_s <= end + 1e-9:
            frames.append((f.time_s, _exposed(f.frame, recording, noise_rng)))
    result = trial.result

    records = _joint_records(np.array(times), np.array(position), np.array(velocity), np.array(effort), names,
                             recording, joint_rng)
    drops = _drops(len(frames), recording.dropped_frames, drop_rng)
    image_records, dropped_s = _image_records(frames, drops, camera, recording, stamp_rng)
    records += image_records
    records.sort(key=lambda r: (r[3], r[0] != JOINTS_TOPIC))  # log-time order, as rosbag2 writes

    with open(out, "wb") as fh:
        writer = Writer(fh, compression=CompressionType.ZSTD)
        schemas = {t: writer.register_msgdef(t, d) for t, d in MSG_DEFINITIONS.items()}
        writer.add_metadata(METADATA_NAME, label(config, recording, dropped_s))
        for topic, ros_type, message, log_ns, publish_ns in records:
            writer.write_message(topic, schemas[ros_type], message, log_time=log_ns, publish_time=publish_ns)
        writer.finish()
    joints = sum(1 for r in records if r[0] == JOINTS_TOPIC)
    images = sum(1 for r in records if r[0] == IMAGE_TOPIC)
    return Made(out, out.stat().st_size, joints, images, dropped_s, result)


def label(config: TrialConfig, recording: Recording, dropped_s: tuple[float, ...]) -> dict[str, str]:
    """The `paperviz.synthetic` metadata record: strings only, as MCAP metadata holds."""
    camera = {"topic": IMAGE_TOPIC, "fps": config.fps, "window_s": list(recording.camera_window_s),
              "size_px": [800, 600], "jpeg_quality": recording.jpeg_quality,
              "dropped_at_s": [round(t, 6) for t in dropped_s], "jitter_s": recording.camera_jitter_s,
              "read_noise": recording.read_noise, "shot_noise_gain": recording.shot_noise_gain,
              "exposure_sigma": recording.exposure_sigma}
    return {
        "synthetic": "true",
        "made_by": "tools/make_robot_bag.py",
        "from": json.dumps(asdict(config)),
        "scenario": config.scenario,
        "paper": config.paper,
        "trial_start_ns": str(TRIAL_START_NS),
        "joint_map": json.dumps(JOINT_MAP),
        "camera": json.dumps(camera),
        "recording": json.dumps(recording.to_dict()),
        "paperviz_version": __version__,
        "note": "a simulated trial written as a robot would record it: no robot took part",
    }


def _exposed(frame: np.ndarray, r: Recording, rng: np.random.Generator) -> bytes:
    """The rendered (H, W) uint8 frame as the camera delivers it: exposure, noise, 8 bits, JPEG."""
    signal = frame.astype(np.float32) * np.float32(1.0 + r.exposure_sigma * rng.standard_normal())
    sigma = np.sqrt(np.float32(r.read_noise ** 2) + np.float32(r.shot_noise_gain) * signal)
    noisy = signal + sigma * rng.standard_normal(frame.shape, dtype=np.float32)
    pixels = np.clip(np.rint(noisy), 0, 255).astype(np.uint8)
    ok, buf = cv2.imencode(".jpg", pixels, [cv2.IMWRITE_JPEG_QUALITY, r.jpeg_quality, cv2.IMWRITE_JPEG_OPTIMIZE, 1])
    if not ok:
        raise RuntimeError("OpenCV could not encode a frame as JPEG")
    return buf.tobytes()


def _stamp(ns: int) -> dict:
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def _latency_ns(rng: np.random.Generator, fixed_mean: tuple[float, float], n: int) -> np.ndarray:
    fixed, mean = fixed_mean
    return np.rint((fixed + rng.exponential(mean, n)) * 1e9).astype(np.int64)


def _monotonic(ns: np.ndarray) -> np.ndarray:
    """Receive times on one subscription never go backwards."""
    return np.maximum.accumulate(ns)


def _joint_records(t: np.ndarray, q: np.ndarray, qd: np.ndarray, tau: np.ndarray, names: tuple[str, ...],
                   r: Recording, rng: np.random.Generator) -> list:
    """1 kHz JointState records from the trial's 2 ms samples: (N,) times (s), (N, J) values."""
    period_ns = int(round(1e9 / r.joint_rate_hz))
    ticks = np.arange(int(round(t[0] * 1e9)) // period_ns, int(round(t[-1] * 1e9)) // period_ns + 1)
    at = ticks * period_ns / 1e9
    driver = list(JOINT_MAP)  # the driver's order
    order = [names.index(JOINT_MAP[d]) for d in driver]
    lsb = 2.0 * math.pi / 2 ** r.encoder_bits

    def sampled(values: np.ndarray, step: float) -> np.ndarray:
        out = np.stack([np.interp(at, t, values[:, j]) for j in order], axis=1)
        return np.rint(out / step) * step

    pos, vel, eff = sampled(q, lsb), sampled(qd, r.velocity_lsb), sampled(tau, r.effort_lsb)
    jitter = np.rint(rng.normal(0.0, r.servo_jitter_s, len(ticks)) * 1e9).astype(np.int64)
    stamps = TRIAL_START_NS + ticks * period_ns + jitter
    publish = stamps + _latency_ns(rng, (0.3 * r.joint_latency_s[0], 0.0), len(ticks))
    logs = _monotonic(stamps + _latency_ns(rng, r.joint_latency_s, len(ticks)))
    records = []
    for k in range(len(ticks)):
        message = {"header": {"stamp": _stamp(int(stamps[k])), "frame_id": ""}, "name": driver,
                   "position": pos[k].tolist(), "velocity": vel[k].tolist(), "effort": eff[k].tolist()}
        records.append((JOINTS_TOPIC, "sensor_msgs/msg/JointState", message, int(logs[k]), int(publish[k])))
    return records


def _drops(count: int, drops: int, rng: np.random.Generator) -> set[int]:
    """Which frames the camera drops: a few, never the first or last five of the window."""
    return set(int(i) for i in rng.choice(np.arange(5, count - 5), size=drops, replace=False))


def _image_records(frames: list[tuple[float, bytes]], drops: set[int], camera, r: Recording,
                   rng: np.random.Generator) -> tuple[list, tuple[float, ...]]:
    """CompressedImage and CameraInfo records of the frames kept; and the dropped frames' times (s)."""
    n = len(frames)
    nominal = np.array([TRIAL_START_NS + int(round(t * 1e9)) for t, _ in frames], np.int64)
    stamps = nominal + np.rint(rng.normal(0.0, r.camera_jitter_s, n) * 1e9).astype(np.int64)
    publish = stamps + _latency_ns(rng, r.image_encode_s, n)
    logs = _monotonic(publish + _latency_ns(rng, r.image_transport_s, n))
    info_logs = stamps + _latency_ns(rng, (80e-6, 20e-6), n)  # camera info skips the encoder
    k = camera.intrinsics
    info = {"height": k.height, "width": k.width, "distortion_model": "plumb_bob", "d": [0.0] * 5,
            "k": [k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0], "r": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            "p": [k.fx, 0.0, k.cx, 0.0, 0.0, k.fy, k.cy, 0.0, 0.0, 0.0, 1.0, 0.0], "binning_x": 0, "binning_y": 0,
            "roi": {"x_offset": 0, "y_offset": 0, "height": 0, "width": 0, "do_rectify": False}}
    records = []
    for i, (_, jpeg) in enumerate(frames):
        if i in drops:
            continue
        header = {"stamp": _stamp(int(stamps[i])), "frame_id": CAMERA_FRAME}
        records.append((IMAGE_TOPIC, "sensor_msgs/msg/CompressedImage",
                        {"header": header, "format": "mono8; jpeg compressed mono8", "data": jpeg},
                        int(logs[i]), int(publish[i])))
        records.append((INFO_TOPIC, "sensor_msgs/msg/CameraInfo", {"header": header, **info},
                        int(info_logs[i]), int(info_logs[i])))
    return records, tuple(frames[i][0] for i in sorted(drops))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=OUT, help=f"the bag to write (default {OUT.relative_to(REPO)})")
    args = parser.parse_args()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    c = CONFIG
    print(f"simulating {c.scenario} {c.trigger} {c.paper} seed {c.seed} …", flush=True)
    t0 = time.perf_counter()
    made = make(args.out)
    r = made.result
    print(f"  trial: {'success' if r.success else f'failure ({r.failure})'}, shapes {'→'.join(r.shape_sequence)}, "
          f"trigger {r.trigger_times}", flush=True)
    print(f"  {made.joint_messages} joint states, {made.image_messages} images "
          f"(dropped at {', '.join(f'{t:.3f}' for t in made.dropped_s)} s), {made.size_bytes / 1e6:.2f} MB, "
          f"{time.perf_counter() - t0:.1f} s → {made.path}", flush=True)
    if made.size_bytes >= MAX_BYTES:
        print(f"UNEXPECTED: {made.size_bytes / 1e6:.2f} MB, over the {MAX_BYTES / 1e6:.0f} MB limit", file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()

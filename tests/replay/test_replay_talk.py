"""The replay as a talk shows it: B drawn from the first moment with a time of its own trial,
the alignment said without contradiction, a simulation named by its parameters and code, runs
told apart, both sheets framed whole, and an exported picture whose titles and data fit."""

from __future__ import annotations

import dataclasses
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from paperviz.replay.align import Alignment, align, trigger_sentence
from paperviz.replay.display import RecordingScene
from paperviz.replay.export import comparison
from paperviz.replay.framing import Margins, frame
from paperviz.replay.naming import parameters_text, stored_text
from paperviz.replay.recording import Recording
from paperviz.replay.simulation_key import code_version, simulation_key, source_hash
from paperviz.sim.config import TrialConfig

SESSIONS = Path(__file__).resolve().parents[2] / "sessions"
# The pair: A triggered at 1.360 s, B (its simulation) at 1.356 s.
AT_TRIGGER = Alignment("trigger", 1.360, 1.356)


@pytest.fixture(scope="module")
def one_handed():
    return Recording(SESSIONS / "one-handed-A4-vision.mcap")


def test_b_is_shown_from_a_first_moment_at_a_time_of_its_own_trial(one_handed):
    b = one_handed
    first_a = b.start_s  # A starts at 2 ms too
    assert AT_TRIGGER.b_time(first_a) < b.start_s  # the issue's −0.002 s: before B's trial began
    t_b = AT_TRIGGER.b_shown(first_a, b.start_s, b.end_s)
    assert t_b == pytest.approx(b.start_s) and t_b >= 0
    frame_b = RecordingScene(b).at(t_b)
    assert frame_b is not None and frame_b.particle_q.shape[0] > 0  # a sheet to draw
    assert AT_TRIGGER.b_shown(1.360, b.start_s, b.end_s) == pytest.approx(1.356)  # inside: as aligned
    assert AT_TRIGGER.b_shown(99.0, b.start_s, b.end_s) == b.end_s


def test_the_alignment_sentence_states_the_times_it_compares():
    text = trigger_sentence(AT_TRIGGER, 1.360, 1.356)
    assert "A's trigger at 1.360 s, B's at 1.356 s" in text
    assert "B's clock = A's − 4.0 ms" in text and "at the same moment as A's (at 1.360 s on A's clock)" in text
    unshifted = trigger_sentence(Alignment("start", 0.002, 0.002), 1.360, 1.356)
    assert "Aligned at the start: B's clock = A's," in unshifted and "4.0 ms before A's" in unshifted
    slid = trigger_sentence(Alignment("trigger", 1.360, 1.356, 0.003), 1.360, 1.356)
    assert "A's − 1.0 ms" in slid and "3.0 ms before A's" in slid  # B shown 3 ms later: its trigger earlier


def test_a_simulation_is_named_by_its_parameters_and_the_code_that_runs_it(tmp_path):
    config = dataclasses.asdict(TrialConfig(scenario="one-handed"))
    key = simulation_key(config)
    assert len(key) == 32 and key == simulation_key(dict(reversed(list(config.items()))))
    assert simulation_key({**config, "seed": 1}) != key
    assert simulation_key({**config, "stiffness_factor": 1.1}) != key
    assert simulation_key(config, code="0.1.0+000000000000") != key
    assert code_version().startswith(__import__("paperviz").__version__ + "+")
    copy = tmp_path / "paperviz"
    shutil.copytree(Path(__import__("paperviz").__file__).parent / "sim", copy / "sim")
    before = source_hash(copy)
    step = copy / "sim" / "config.py"
    step.write_text(step.read_text() + "\n# a change to the simulator\n")
    assert source_hash(copy) != before


def test_runs_are_told_apart_by_their_parameters_and_when_they_were_stored():
    config = dataclasses.asdict(TrialConfig(scenario="one-handed"))
    assert parameters_text(config) == "seed 0"
    fitted = {**config, "seed": 3, "stiffness_factor": 1.1349, "drag_factor": 0.9}
    assert parameters_text(fitted) == "seed 3, stiffness ×1.13, drag ×0.9"
    assert parameters_text(None) == ""
    now = 1_800_000_000.0
    assert stored_text(now, now).count(":") == 2 and stored_text(now - 3 * 86400, now)[:3].isalpha()


def test_both_sheets_are_framed_whole_and_centred_below_the_titles():
    boxes = [np.array([[-0.45, -0.16, -0.22], [-0.15, 0.105, 0.11]]),
             np.array([[0.15, -0.16, -0.22], [0.45, 0.105, 0.11]])]
    corners = np.array([[x, y, z] for lo, hi in boxes for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                        for z in (lo[2], hi[2])])
    for aspect in (0.7, 1.0, 1.8):  # a narrow view beside panels, a square, a wide screen
        margins = Margins(0.03, 0.03, 0.2, 0.03)
        pose = frame(corners, math.radians(50), aspect, math.radians(38), 0.0, margins)
        p = pose.project(corners)
        assert p[:, 0].min() >= -1 + 2 * 0.03 - 1e-6 and p[:, 0].max() <= 1 - 2 * 0.03 + 1e-6
        assert p[:, 1].min() >= -1 + 2 * 0.03 - 1e-6 and p[:, 1].max() <= 1 - 2 * 0.2 + 1e-6
        width, height = np.ptp(p[:, 0]) / 2, np.ptp(p[:, 1]) / 2
        assert max(width / 0.94, height / 0.77) > 0.99  # as large as fits: no empty half
        assert (p[:, 1].max() + p[:, 1].min()) / 2 == pytest.approx(-0.17, abs=0.02)  # centred below the band
        look = np.subtract(pose.look_at, pose.position)
        assert -look[2] / np.linalg.norm(look) == pytest.approx(math.sin(math.radians(38)))  # from above, not edge-on
        assert pose.project(np.array([pose.point_at(-0.9, 0.8)]))[0] == pytest.approx([-0.9, 0.8])


def test_the_exported_picture_fits_its_titles_scales_to_its_data_and_shows_equal_traces(one_handed):
    b = Recording(SESSIONS / "one-handed-A4-vision.mcap")  # B equal to A: the traces coincide
    fig = comparison(one_handed, b, align(one_handed.marks, b.marks, "trigger"), 0.002)
    try:
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        box = fig.bbox
        texts = [t for ax in fig.axes for t in (ax.title, ax._left_title, ax.xaxis.label, ax.yaxis.label)
                 if t.get_text()]
        assert any(t.get_text().startswith("B: ") for t in texts)
        for t in texts:
            e = t.get_window_extent(renderer)
            assert e.x0 >= box.x0 - 0.5 and e.x1 <= box.x1 + 0.5 and e.y1 <= box.y1 + 0.5, t.get_text()
        tight = fig.get_tightbbox(renderer)
        assert tight.x0 >= -0.01 and tight.x1 <= fig.get_figwidth() + 0.01 and tight.y1 <= fig.get_figheight() + 0.01
        plot = fig.axes[-1]
        lo, hi = plot.get_ylim()
        lines = {ln.get_label(): ln for ln in plot.get_lines()}
        data = np.concatenate([np.asarray(ln.get_ydata(), float) for ln in lines.values()])
        data = data[np.isfinite(data)]
        assert lo < data.min() and data.max() < hi  # nothing clipped
        assert hi - lo < 3 * (data.max() - data.min()) + 0.3  # scaled to the data, not a fixed ±3 rad
        a_line, b_line = lines["A (beta)"], lines["B (aligned)"]
        assert b_line.get_linestyle() != a_line.get_linestyle() and b_line.get_linewidth() < a_line.get_linewidth()
        assert b_line.get_zorder() > a_line.get_zorder()  # B drawn over A
        assert "A's trigger at 1.356 s, B's at 1.356 s" in plot._left_title.get_text()
    finally:
        import matplotlib.pyplot as plt

        plt.close(fig)

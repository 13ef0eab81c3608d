"""The 3D view is framed on the sheet: the box each operation's sheet moves in holds it over
a whole trial, and the camera frame_view sets sees every corner of that box."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from paperviz.sim.config import TrialConfig
from paperviz.sim.trial import Trial
from paperviz.view.display import SceneSetup
from webapp.ui.page import frame_view
from webapp.ui.scene import framing_of


@pytest.mark.parametrize("scenario", ["one-handed", "two-handed"])
def test_the_framed_box_holds_the_sheet_through_the_whole_trial(scenario):
    trial = Trial(TrialConfig(scenario, "vision", "A4"))
    box = framing_of(SceneSetup.of(trial.setup))
    low, high = np.asarray(box.low), np.asarray(box.high)
    q = np.concatenate([f.particle_q for i, f in enumerate(trial.frames()) if i % 10 == 0])
    assert trial.result.success
    slack = 0.01  # m: a corner of the sheet may brush the box's edge
    assert np.all(q >= low - slack) and np.all(q <= high + slack)


def camera(fov: float, width: int, height: int) -> SimpleNamespace:
    return SimpleNamespace(camera=SimpleNamespace(fov=fov, aspect=width / height))


def in_view(client, point) -> tuple[float, float]:
    """The point's place in the view, −1 … 1 across and up when it is inside."""
    eye, at = np.asarray(client.camera.position), np.asarray(client.camera.look_at)
    forward = (at - eye) / np.linalg.norm(at - eye)
    right = np.cross(forward, (0.0, 0.0, 1.0))
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    rel = np.asarray(point) - eye
    depth = rel @ forward
    ty = math.tan(client.camera.fov / 2)
    return (rel @ right) / depth / (ty * client.camera.aspect), (rel @ up) / depth / ty


@pytest.mark.parametrize("width,height", [(720, 720), (1200, 700), (500, 800)])
def test_frame_view_sees_every_corner_of_the_box_and_fills_the_view(width, height):
    low, high, view = (-0.15, -0.18, -0.22), (0.15, 0.1, 0.12), (0.35, 0.75, 0.55)
    client = camera(0.87, width, height)
    frame_view(client, low, high, view)
    places = np.array([in_view(client, (x, y, z)) for x in (low[0], high[0]) for y in (low[1], high[1])
                       for z in (low[2], high[2])])
    assert np.all(np.abs(places) <= 1.0)  # nothing of the box cut off
    assert np.abs(places).max() > 0.8  # and no empty view round a small sheet
    back = np.asarray(client.camera.position) - np.asarray(client.camera.look_at)
    assert back / np.linalg.norm(back) == pytest.approx(np.asarray(view) / np.linalg.norm(view))

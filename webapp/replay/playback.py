"""The replay page's clock and alignment: the "Player" folder (the timeline with a mark at every
event, play and pause, frame steps, speed, a loop range, A's trigger) driving one Player
(paperviz.replay.player), and the "Alignment" folder (where B is aligned to A, a fine
offset, the two triggers' times and the gap the alignment leaves between them)."""

from __future__ import annotations

from typing import Callable

import numpy as np
import viser

from paperviz.replay.align import STRAIGHT_REASONS, Alignment, anchors, trigger_sentence
from paperviz.replay.align import align as align_at
from paperviz.replay.player import Player, Span
from paperviz.replay.recording import Recording
from webapp.ui.page import Guard

FRAME_S = 0.002  # the timeline's step: one camera frame at 500 fps
OFFSET_S = 0.2  # the fine offset's range, ± s


class PlayerPanel:
    """The "Player" folder and the keys (space plays and pauses, the arrows step a frame);
    `player` is the clock of the recording opened last (None before one). redraw(): draw the
    page's new time at once (a seek should not wait for the next tick)."""

    def __init__(self, client: viser.ClientHandle, guard: Guard, redraw: Callable[[], None]) -> None:
        self.client = client
        self.guard = guard
        self.redraw = redraw
        self.player: Player | None = None
        self.trigger_s: float | None = None  # A's
        self._setting_time = False
        gui = client.gui
        with gui.add_folder("Player") as self.folder:
            self.timeline = gui.add_slider("Time (s)", 0.0, 1.0, FRAME_S, 0.0)
            self.play_button = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY, hint="space")
            self.back_button = gui.add_button("◀ frame", hint="left arrow")
            self.next_button = gui.add_button("frame ▶", hint="right arrow")
            self.speed = gui.add_slider("Speed ×", 0.05, 4.0, 0.05, 0.25)
            self.loop = gui.add_checkbox("Loop a range", False)
            self.loop_range = gui.add_multi_slider("Range (s)", 0.0, 1.0, FRAME_S, (0.0, 1.0))
            self.goto_trigger = gui.add_button("Go to A's trigger")

    def wire(self) -> None:
        """Connect the folder's widgets and the keys (after the page has all its parts)."""
        on, gui = self.guard.on, self.client.gui
        self.timeline.on_update(on(self._scrubbed))
        self.play_button.on_click(on(self.toggle_play))
        self.back_button.on_click(on(lambda: self.step(-1)))
        self.next_button.on_click(on(lambda: self.step(1)))
        self.speed.on_update(on(lambda: self.player and self.player.set_speed(self.speed.value)))
        self.loop.on_update(on(self._set_loop))
        self.loop_range.on_update(on(self._set_loop))
        self.goto_trigger.on_click(on(self._to_trigger))
        gui.add_command("Play / pause", hotkey="space").on_trigger(on(self.toggle_play))
        gui.add_command("Back a frame", hotkey="arrowleft").on_trigger(on(lambda: self.step(-1)))
        gui.add_command("On a frame", hotkey="arrowright").on_trigger(on(lambda: self.step(1)))

    def new_player(self, rec: Recording) -> Player:
        """A clock over rec's span at the chosen speed (the caller shows it: `reset`)."""
        self.player = Player(Span(rec.start_s, rec.end_s))
        self.player.set_speed(float(self.speed.value))
        self.trigger_s = rec.trigger_s
        return self.player

    def reset(self, rec: Recording) -> None:
        """A timeline for this recording: its span, a mark at every phase switch, trigger
        firing, shape change (labelled with the shape), crease and slip (a slider's marks are
        set when it is made: it is made again)."""
        marks = []
        for m in rec.marks:
            if m.kind == "switch" and m.reason in STRAIGHT_REASONS:
                marks.append((round(m.time_s, 3), "switch"))
            elif m.kind == "shape":
                marks.append((round(m.time_s, 3), m.shape))
            elif m.kind in ("switch", "crease", "slip", "trigger"):
                marks.append(round(m.time_s, 3))
        order = self.timeline.order
        self.timeline.remove()
        with self.folder:
            self.timeline = self.client.gui.add_slider("Time (s)", rec.start_s, rec.end_s, FRAME_S, rec.start_s,
                                                       marks=tuple(marks) or None, order=order)
        self.timeline.on_update(self.guard.on(self._scrubbed))
        self.loop_range.min, self.loop_range.max = rec.start_s, rec.end_s
        self.loop_range.value = (rec.start_s, rec.end_s)
        self.loop.value = False

    def show_time(self, t: float) -> None:
        """Move the timeline to t without it seeking the player."""
        self._setting_time = True
        self.timeline.value = round(t, 3)
        self._setting_time = False

    def toggle_play(self) -> None:
        p = self.player
        if p is None:
            return
        if p.playing:
            p.pause()
        else:
            p.play()
        self.play_button.label = "Pause" if p.playing else "Play"

    def step(self, frames: int) -> None:
        if self.player is not None:
            self.player.step(frames)
            self.play_button.label = "Play"
            self.redraw()

    def _scrubbed(self) -> None:
        if self.player is not None and not self._setting_time:
            self.player.seek(float(self.timeline.value))
            self.redraw()

    def _set_loop(self) -> None:
        if self.player is None:
            return
        lo, hi = self.loop_range.value
        self.player.set_loop(Span(lo, hi) if self.loop.value and hi > lo else None)

    def _to_trigger(self) -> None:
        if self.player is not None and self.trigger_s is not None:
            self.player.seek(self.trigger_s)
            self.redraw()


class AlignmentPanel:
    """The "Alignment" folder: an anchor both recordings have, the fine offset (s), and the
    line giving both triggers' times and how far apart the alignment puts them."""

    def __init__(self, gui: viser.GuiApi) -> None:
        with gui.add_folder("Alignment"):
            self.align_choice = gui.add_dropdown("Align at", ("start",), initial_value="start")
            self.offset = gui.add_slider("Fine offset (s)", -OFFSET_S, OFFSET_S, 0.001, 0.0,
                                         hint="B later (+) or earlier (−)")
            self.gap = gui.add_markdown("")

    def set_choices(self, a: Recording, b: Recording | None, wanted: str = "start") -> None:
        """The anchors both have (A's alone without B), wanted chosen if it is one."""
        common = anchors(a.marks)
        if b is not None:
            theirs = set(anchors(b.marks))
            common = [x for x in common if x in theirs]
        self.align_choice.options = tuple(common)
        self.align_choice.value = wanted if wanted in common else "start"

    def set_offset(self, offset_s: float) -> None:
        self.offset.value = float(np.clip(offset_s, -OFFSET_S, OFFSET_S))

    def align(self, a: Recording, b: Recording) -> Alignment:
        """B on A's clock as chosen, and the triggers' gap said."""
        alignment = align_at(a.marks, b.marks, self.align_choice.value, float(self.offset.value), a.start_s, b.start_s)
        if a.trigger_s is not None and b.trigger_s is not None:
            self.gap.content = trigger_sentence(alignment, a.trigger_s, b.trigger_s)
        else:
            self.gap.content = "One of them has no trigger switch to compare."
        return alignment

    def link_query(self) -> dict[str, str]:
        """The link's align= and offset= (offset only when set)."""
        q = {"align": self.align_choice.value}
        if abs(float(self.offset.value)) > 1e-9:
            q["offset"] = f"{float(self.offset.value):.3f}"
        return q

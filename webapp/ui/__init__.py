"""What the live and the replay page share: page helpers, a trial's parameter widgets, the 3D scene.

page.py — one page in one viser client:
    open_page(gui, intro)            the shared theme (light, large controls, no logo) and the intro
    StatusLine(gui, text)            the status line: .say(text) (nothing once .close()d), .content
    Guard(say, log, where, refused=(...))
        guard(action)                runs action(); a `refused` exception is said "**That did not
                                     work:** …", any other logged and said "**Something went wrong:** …"
        guard.on(action)             the same as a viser callback: handle.on_click(guard.on(self.start))
    dock(gui, panel, width, main_width=MAIN_WIDTH)   side panel right at width px, the controls left
    look_from(client, position, look_at)   the 3D view's first camera pose (m)
    frame_view(client, low, high, view)    the 3D view on the box low–high (m), seen from direction view
    add_reset_view(gui)              a "Reset view" button (wired to SceneView.frame(client, again=True))
    blank_image()                    (300, 400, 3) uint8 dark grey: a camera image before there is one
    empty_series(n)                  uPlot data of n series (time first) showing nothing
    decode_jpeg(data)                (h, w, 3) uint8 RGB of JPEG bytes, for GuiImageHandle.image

options.py — widgets made from paperviz.sim.options.RunOptions (choices, bounds and units are
the model's; labels, hints and a slider's useful span are in WIDGETS, once for both pages):
    w = OptionWidgets(gui, ("paper", "trigger", "stiffness_factor", "seed"), initial={...}, hints=True)
    w["seed"]                        the viser handle of one field's widget
    w.values()                       {field: value} as the model takes it ("usual" → None, …)
    w.options(occlusion=[1.3, 0.3])  a validated RunOptions (pydantic ValidationError when a value is
                                     refused: field_errors(err) says why, as the API and the CLI do)
    w.set(field, value)              show a value (a slider's clipped into its span)
    w.add(gui, field, value=None)    one more field's widget, after one the page added itself
    bounds(field), unit(field), WIDGETS

hand.py — HandDrawing(scene, root, setup): the hand as solids (palms, two-link fingers with joints,
    sponge pads, the one-handed arm; paperviz.view.hand_geometry), drawn at home until .show(frame).

scene.py — SceneView(scene, root="", offset=(0, 0, 0), title="", floor=True, camera_scale=0.25):
    one trial's 3D scene in a client: build(setup, first=None) once a trial, show(frame) each
    DisplayFrame, note(text), clear(); the caller keeps build and show from running at once.
    frame(client, again=False)   the 3D view on the sheet (its operation's Sweep in SWEEPS), when
                                 another operation or paper is built, or again (reset view)

colour_bar.py — add_colour_bar(gui): the key to the 3D view (the curvature bands in 1/m,
    concave / flat / convex; the crease line; the camera's frustum), one HTML strip.

chart.py — Chart(gui.add_uplot(..., legend=NOT_LIVE)).show(series, scales, data): a uPlot chart whose
    legend says its readings in the series' names (named(x_label, styles, readings)), names and
    ranges (scales(x_range, y_range), time_range(t)) sent only when they change.
"""

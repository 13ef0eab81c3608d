"""`paperviz inspect` and `convert`: a log's summary (a ROS 2 bag decoded message by message),
and a robot's ROS 2 bag imported as a paperviz log."""

from __future__ import annotations

import json
from typing import Optional

import typer
from rich.table import Table

from paperviz.cli.common import RECOVERED_EXIT, library_error, run_options, stdout_console
from paperviz.sim.options import choices


def inspect(
    file: str = typer.Argument(..., help="A paperviz log or any MCAP file (a ROS 2 bag too)."),
    as_json: bool = typer.Option(False, "--json", help="Print the summary as one JSON object."),
    decode: bool = typer.Option(True, help="ROS 2 bags: decode every message first, to find topics that cannot be."),
) -> None:
    """Summarise a log without reading its messages: topics, counts, duration, metadata.

    A ROS 2 bag (profile ros2) is also decoded message by message (unless --no-decode): a
    topic that cannot be decoded ends it with one error line naming the topic and why.

    Exit codes: 0 a sound file; 1 unreadable (one `error:` line); 3 damaged or unfinished
    but partly recovered (the summary of what was read, and what was lost)."""
    from rich.text import Text

    from paperviz.errors import PaperVizError
    from paperviz.log.reader import LogReader

    try:
        summary = LogReader(file).summary()
        if decode and summary.profile == "ros2" and not summary.recovered:
            from paperviz.log.ros2.bag import check_bag

            check_bag(file)
    except PaperVizError as err:
        library_error(err)
    if as_json:
        typer.echo(json.dumps(summary.to_dict()))
        if summary.recovered:
            raise typer.Exit(RECOVERED_EXIT)
        return
    console = stdout_console()
    kind = f"profile {summary.profile}" if summary.profile else "paperviz log" if "source" in summary.metadata \
        else "plain MCAP"
    table = Table(title=f"{summary.path} ({kind}, {'indexed' if summary.indexed else 'no index'})")
    for col, justify in (("topic", "left"), ("schema", "left"), ("messages", "right")):
        table.add_column(col, justify=justify)
    for t in summary.topics:
        table.add_row(t.name, t.schema or "-", str(t.messages))
    console.print(table)
    console.print(f"{summary.messages} messages over {summary.duration_s:.3f} s "
                  f"({summary.start_ns / 1e9:.3f} s to {summary.end_ns / 1e9:.3f} s)")
    if summary.metadata:
        console.print("metadata:")
        for key, value in summary.metadata.items():
            try:  # nested values (the trial's config) are JSON: shown compactly
                parsed = json.loads(value)
                if isinstance(parsed, (dict, list)):
                    value = json.dumps(parsed, separators=(",", ":"))
            except ValueError:
                pass
            lines = value.splitlines() or [""]
            more = f" … ({len(lines)} lines; --json has them all)" if len(lines) > 1 else ""
            console.print(Text(f"  {key}: {lines[0]}{more}"), soft_wrap=True)
    if summary.recovered or not summary.indexed:
        text = f"damaged or unfinished: {summary.note}" if summary.recovered else summary.note
        console.print(Text(text, style="yellow"), soft_wrap=True)
    if summary.recovered:
        raise typer.Exit(RECOVERED_EXIT)


def convert(
    bag: str = typer.Argument(..., help="A rosbag2 MCAP file (profile ros2, CDR messages)."),
    out: str = typer.Argument(..., help="The paperviz log to write (.mcap)."),
    joints_topic: Optional[str] = typer.Option(None, "--joints-topic", help="Bag topic of sensor_msgs/msg/JointState "
                                               "(default: the one topic of that type)."),
    image_topic: Optional[str] = typer.Option(None, "--image-topic", help="Bag topic of "
                                              "sensor_msgs/msg/CompressedImage or Image (default: the one topic of "
                                              "those types)."),
    scenario: Optional[str] = typer.Option(None, metavar="<" + "|".join(choices("scenario")) + ">",
                                           help="Calibrate the camera as that trial would and add curvature from "
                                           "the frames (default: no curvature)."),
    paper: str = typer.Option("A4", metavar="<" + "|".join(choices("paper")) + ">",
                              help="Paper preset for the calibration."),
    skip_undecodable: bool = typer.Option(False, "--skip-undecodable", help="Import even when other topics of "
                                          "the bag cannot be decoded."),
) -> None:
    """Import a ROS 2 bag: joint states and camera frames (and curvature seen in them) as a paperviz log."""
    from rich.progress import Progress

    from paperviz.errors import PaperVizError  # LogError, BagImportError, InvalidParameter, …
    from paperviz.log.ros2.convert import import_bag
    from paperviz.log.ros2.options import ImportOptions, VisionSetup
    from paperviz.log.writer import check_path
    from paperviz.sim.setup import calibration_for

    setup = run_options({"scenario": scenario, "paper": paper})  # the same names and checks as `run`
    console = stdout_console()
    try:
        check_path(out)
        options = ImportOptions(joints_topic=joints_topic, image_topic=image_topic,
                                vision=VisionSetup(setup.scenario, setup.paper) if scenario else None,
                                calibrate=calibration_for,
                                skip_undecodable=skip_undecodable)
        if console.is_terminal:
            with Progress(console=console, transient=True) as bar:
                task = bar.add_task("converting", total=None)
                report = import_bag(bag, out, options,
                                    progress=lambda done, total: bar.update(task, completed=done, total=total))
        else:
            report = import_bag(bag, out, options)
    except PaperVizError as err:
        library_error(err)
    counts = ", ".join(f"{topic} {n}" for topic, n in report.counts.items() if n or topic != "/vision/curvature")
    curvature = "curvature added" if report.curvature == "added" else (
        "no curvature: give --scenario and --paper to calibrate" if report.curvature == "no-calibration" else
        "no frames, no curvature")
    typer.echo(f"{report.out}: {counts} from {report.bag.name} ({report.duration_ns / 1e9:.2f} s, "
               f"{len(report.skipped)} bag topics not imported; {curvature})")

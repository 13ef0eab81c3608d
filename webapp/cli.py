"""`paperviz serve`: the web server, plugged into the paperviz command line (an entry point
in the group "paperviz.commands", so the library's CLI knows nothing of the web layer).

The port is bound here, before the app starts, so a port that is taken is one clear error
naming it, and uvicorn serves on that very socket. `--port 0` lets the system choose a free
port: the first line printed names it, and `--port-file PATH` writes it to PATH once bound (how
tests/net.py and the benchmarks start a server, with no free-port race).
"""

from __future__ import annotations

import os
import socket
from pathlib import Path
from typing import Optional

import typer

USAGE_EXIT = 2
FAILED_EXIT = 1


def _error(code: int, message: str) -> None:
    typer.echo("error: " + message, err=True)
    raise typer.Exit(code)


def bind(host: str, port: int) -> socket.socket:
    """A listening TCP socket on host:port; OSError says why not."""
    info = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)[0]
    sock = socket.socket(info[0], socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind(info[4])
        sock.listen(128)
    except OSError:
        sock.close()
        raise
    sock.set_inheritable(True)
    return sock


def serve(
    host: Optional[str] = typer.Option(None, help="Interface to listen on (default 127.0.0.1; 0.0.0.0: every "
                                       "interface). Also PAPERVIZ_HOST."),
    port: Optional[int] = typer.Option(None, help="The one port the server uses (default 8000; --port 0: a free one "
                                       "the system chooses, named on the first line). Also PAPERVIZ_PORT."),
    port_file: Optional[Path] = typer.Option(None, "--port-file", help="Write the port listened on to this file, "
                                             "once bound (whole or not at all): a program that started the server "
                                             "with --port 0 reads it there."),
    data_dir: Optional[str] = typer.Option(None, "--data-dir", help="Folder for runs and uploads (default sessions/). "
                                           "Also PAPERVIZ_DATA_DIR."),
    max_simulations: Optional[int] = typer.Option(None, "--max-simulations", help="Simulations at once, live and API "
                                                  "(default: the number of cores). Also PAPERVIZ_MAX_SIMULATIONS."),
    cluster: Optional[str] = typer.Option(None, "--cluster", help="Run the live demo's simulations as Ray actors on "
                                          "a cluster: ray://HOST:PORT, auto (the cluster this machine is in) or "
                                          "local[:N]; the cap becomes its CPUs. Also PAPERVIZ_CLUSTER (docs/cluster.md)."),
    allowed_origins: Optional[str] = typer.Option(None, "--allowed-origins", help="Origins browsers may connect "
                                                  "from, comma-separated, e.g. https://paper.example.org behind a "
                                                  "reverse proxy (default: the server's own). Also "
                                                  "PAPERVIZ_ALLOWED_ORIGINS (docs/security.md)."),
    uploads: Optional[bool] = typer.Option(None, "--uploads/--no-uploads", help="Whether recordings may be uploaded "
                                           "(default: yes). Also PAPERVIZ_ALLOW_UPLOADS."),
    delete: Optional[bool] = typer.Option(None, "--delete/--no-delete", help="Whether runs and uploads may be "
                                          "deleted (default: yes). Also PAPERVIZ_ALLOW_DELETE."),
) -> None:
    """Start the web server: the landing page, the live demo (/live) and the API (/docs), on one port."""
    import logging

    import uvicorn
    from pydantic import ValidationError

    from webapp.config import Settings
    from webapp.main import create_app

    chosen = port == 0  # the flag only: Settings (and PAPERVIZ_PORT) keep a real port
    given = {k: v for k, v in {"host": host, "port": None if chosen else port, "data_dir": data_dir,
                                "max_simulations": max_simulations, "cluster": cluster,
                                "allowed_origins": allowed_origins, "allow_uploads": uploads,
                                "allow_delete": delete}.items() if v is not None}
    try:
        settings = Settings(**given)
    except ValidationError as exc:
        for e in exc.errors():
            name = "--" + str(e["loc"][0]).replace("_", "-") if e["loc"] else "settings"
            typer.echo(f"error: {name}: {e['msg']}", err=True)
        raise typer.Exit(USAGE_EXIT) from None
    if settings.cluster is not None:
        from paperviz.studies.executors import ClusterError, check_cluster

        try:
            check_cluster(settings.cluster)
        except ClusterError as err:
            _error(FAILED_EXIT, str(err))
    try:
        wanted = 0 if chosen else settings.port
        sock = bind(settings.host, wanted)
    except OSError as err:
        reason = "is already in use" if getattr(err, "errno", None) == 98 else f"cannot be opened ({err.strerror or err})"
        _error(FAILED_EXIT, f"port {wanted} on {settings.host} {reason}: stop what uses it or choose another "
                            "with --port")
    bound = sock.getsockname()[1]  # the port asked for, or the one the system chose for 0
    if port_file is not None:
        written = port_file.with_name(port_file.name + ".tmp")
        try:
            written.write_text(f"{bound}\n")
            os.replace(written, port_file)  # a reader sees the whole port or no file
        except OSError as err:
            sock.close()
            _error(FAILED_EXIT, f"--port-file {port_file} cannot be written ({err.strerror or err})")
    shown = "127.0.0.1" if settings.host in ("0.0.0.0", "::") else settings.host
    url = f"http://{shown}:{bound}/"
    typer.echo(f"paperviz {url}  (live demo: {url}live · API docs: {url}docs) — Ctrl-C stops it")
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    logging.getLogger("websockets").setLevel(logging.WARNING)
    config = uvicorn.Config(create_app(settings), log_level="warning", ws_max_size=16 * 1024 * 1024,
                            timeout_graceful_shutdown=settings.stop_grace_s)
    uvicorn.Server(config).run(sockets=[sock])

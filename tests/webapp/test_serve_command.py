"""`paperviz serve` as a user types it: a taken port is one clear error naming it; `--port 0` is a
free one, named on its first line and in `--port-file`."""

from __future__ import annotations

import socket

from typer.testing import CliRunner

from paperviz.cli import app
from tests.net import Server, get_json


def test_serve_is_a_paperviz_command_with_host_and_port():
    out = CliRunner().invoke(app, ["serve", "--help"])
    assert out.exit_code == 0 and "--host" in out.output and "--port" in out.output


def test_a_taken_port_is_an_error_naming_the_port():
    taken = socket.socket()
    taken.bind(("127.0.0.1", 0))
    taken.listen(1)
    port = taken.getsockname()[1]
    try:
        out = CliRunner().invoke(app, ["serve", "--port", str(port)])
    finally:
        taken.close()
    assert out.exit_code == 1
    assert f"error: port {port} on 127.0.0.1 is already in use" in out.output
    assert "Traceback" not in out.output


def test_bad_settings_are_usage_errors():
    out = CliRunner().invoke(app, ["serve", "--port", "70000"])
    assert out.exit_code == 2 and "--port" in out.output and "Traceback" not in out.output
    out = CliRunner().invoke(app, ["serve", "--max-simulations", "0"])
    assert out.exit_code == 2 and "--max-simulations" in out.output


def test_port_0_is_a_free_port_named_on_the_first_line_and_in_the_port_file(tmp_path):
    with Server(tmp_path, max_simulations=1) as server:  # --port 0 --port-file tmp_path/server.port
        assert 0 < server.port < 65536 and (tmp_path / "server.port").read_text() == f"{server.port}\n"
        assert get_json(server.url + "/api/health")["status"] == "ok"
        lines = server.log_path.read_text().splitlines()
        assert any(line.startswith(f"paperviz http://127.0.0.1:{server.port}/ ") for line in lines)

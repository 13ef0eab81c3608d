"""`paperviz serve` as a user types it: a taken port is one clear error naming it."""

from __future__ import annotations

import socket

from typer.testing import CliRunner

from paperviz.cli import app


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

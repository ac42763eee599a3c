"""``nfnav serve`` binds before it prints, so a busy port is a clear error (exit 2)."""

from __future__ import annotations

import socket

from cli.main import main


def test_a_busy_port_is_refused_with_a_message(capsys) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen(1)
        port = busy.getsockname()[1]
        code = main(["serve", "--port", str(port), "--no-3d"])
    err = capsys.readouterr().err
    assert code == 2
    assert f"cannot listen on 127.0.0.1:{port}" in err and "--port" in err

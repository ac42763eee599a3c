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


def test_accepted_connections_send_without_nagle_delay() -> None:
    """The console's socket names TCP, so asyncio turns Nagle off on every connection it
    accepts (with protocol 0 each keep-alive request after the first waited ~40 ms)."""
    import asyncio

    from cli.commands.serve import listening_socket

    async def accepted_nodelay() -> int:
        seen: asyncio.Future[int] = asyncio.get_running_loop().create_future()

        class Probe(asyncio.Protocol):
            def connection_made(self, transport: asyncio.BaseTransport) -> None:
                sock = transport.get_extra_info("socket")
                seen.set_result(sock.getsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY))
                transport.close()

        sock = listening_socket("127.0.0.1", 0)
        server = await asyncio.get_running_loop().create_server(Probe, sock=sock)
        port = sock.getsockname()[1]
        _, writer = await asyncio.open_connection("127.0.0.1", port)
        try:
            return await asyncio.wait_for(seen, timeout=30.0)
        finally:
            writer.close()
            server.close()

    assert asyncio.run(accepted_nodelay()) != 0


def test_the_console_socket_listens_before_the_server_starts() -> None:
    """The URL is printed before the server runs: a client connecting in between is
    queued, not refused (it is answered once the server accepts)."""
    from cli.commands.serve import listening_socket

    sock = listening_socket("127.0.0.1", 0)
    try:
        client = socket.create_connection(sock.getsockname(), timeout=30.0)
        accepted, _ = sock.accept()
        accepted.close()
        client.close()
    finally:
        sock.close()

"""What a client may send, checked before any reader sees it (no server needed)."""

from __future__ import annotations

import os
import stat

import pytest

from shapedna.errors import ShapeSpecError
from shapedna.web.uploads import UploadError, check_spec, check_upload, private_folder, upload_label, write_private


@pytest.mark.parametrize(
    ("name", "label"),
    [("../../etc/passwd", "passwd"), ("C:\\Users\\x\\part.STEP", "part.STEP"), ("", "upload"),
     (".hidden.off", "hidden.off"), ("a b;rm -rf.off", "a_b_rm_-rf.off")],
)  # fmt: skip
def test_a_client_file_name_becomes_a_label_without_a_path(name, label):
    assert upload_label(name) == label


def test_binary_stl_must_have_the_size_its_header_says():
    triangles = 3
    good = b"\0" * 80 + triangles.to_bytes(4, "little") + b"\0" * (50 * triangles)
    assert check_upload("part.stl", good[:512], len(good)) == ".stl"
    with pytest.raises(UploadError, match="truncated"):
        check_upload("part.stl", good[:512], len(good) - 50)
    assert check_upload("part.stl", b"solid part\n facet", 1000) == ".stl"


@pytest.mark.parametrize(
    ("name", "head", "says"),
    [("x.exe", b"MZ", "not a file the service reads"), ("noext", b"OFF", "suffix none"), ("m.ply", b"OFF\n", ".ply"),
     ("s.step", b"<html>", ".step"), ("e.off", b"", "empty"), ("j.json", b"not json", "JSON object")],
)  # fmt: skip
def test_suffix_and_content_must_agree(name, head, says):
    with pytest.raises(UploadError, match=says):
        check_upload(name, head, len(head))


@pytest.mark.parametrize(
    "spec", ["/etc/passwd", "../x.off", "polygon:/etc/passwd", "sphere:resolution=abc", "", "x" * 500]
)
def test_a_spec_is_a_built_in_shape_or_refused(spec):
    with pytest.raises(ShapeSpecError):
        check_spec(spec)


def test_a_spec_of_a_built_in_shape_passes():
    assert check_spec(" torus:R=2,r=0.5 ") == "torus:R=2,r=0.5"


def test_uploads_are_written_privately_under_random_names(tmp_path):
    folder = private_folder(tmp_path)
    assert stat.S_IMODE(folder.stat().st_mode) == 0o700
    a, b = write_private(folder, b"OFF", ".off"), write_private(folder, b"OFF", ".off")
    assert a != b and a.parent == b.parent == folder and a.suffix == ".off" and len(a.stem) == 32
    assert stat.S_IMODE(os.stat(a).st_mode) == 0o600


def test_the_served_socket_gets_tcp_nodelay_on_every_connection():
    """Without it, Nagle's algorithm and delayed ACKs held every keep-alive response 40 ms (found measuring)."""
    import asyncio
    import socket

    from shapedna.cli.serve import listening_socket

    async def accepted_nodelay() -> int:
        got: asyncio.Future = asyncio.get_running_loop().create_future()

        class Probe(asyncio.Protocol):
            def connection_made(self, transport) -> None:
                sock = transport.get_extra_info("socket")
                got.set_result(sock.getsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY))
                transport.close()

        listener = listening_socket("127.0.0.1", 0)
        server = await asyncio.get_running_loop().create_server(Probe, sock=listener)
        port = listener.getsockname()[1]
        _, writer = await asyncio.open_connection("127.0.0.1", port)
        try:
            return await asyncio.wait_for(got, 10)
        finally:
            writer.close()
            server.close()
            await server.wait_closed()

    assert asyncio.run(accepted_nodelay()) != 0

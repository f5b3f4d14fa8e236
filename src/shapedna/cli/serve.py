"""``shapedna serve``: the web service and page over a store (extra ``web``)."""

from __future__ import annotations

import argparse
import socket
import sys
from pathlib import Path

from .argument_types import POSITIVE, WORKER_COUNT, _int_at_least

__all__ = ["add_serve_parser", "cmd_serve", "listening_socket"]

PORT = _int_at_least(0, "a port number")
QUEUE = _int_at_least(1, "a positive queue length")


def _mebibytes(text: str) -> int:
    value = POSITIVE(text)
    return int(value * 2**20)


def add_serve_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``shapedna serve``."""
    sv = sub.add_parser(
        "serve",
        help="web service and page over a store: upload a part, see its fingerprint, matches and the collection",
        description="Serve the JSON API (/api/v1, schema at /api/v1/openapi.json) and the page (/) over STORE. "
        "Computations run in worker processes; without --token-file the service stores nothing.",
    )
    sv.add_argument("--db", required=True, help="the store: a SQLite file or a postgresql:// URL")
    sv.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1: this machine only)")
    sv.add_argument("--port", type=PORT, default=8000, help="port (default 8000; 0: any free port, printed)")
    where = sv.add_mutually_exclusive_group()
    where.add_argument("--jobs", type=WORKER_COUNT, default=1, help="worker processes computing jobs (default 1)")
    where.add_argument(
        "--scheduler",
        help="compute on this Dask cluster instead (tcp://HOST:8786; extra cluster): workers get the uploads' bytes",
    )
    sv.add_argument("--queue", type=QUEUE, default=16, help="jobs that may wait; more get 429 (default 16)")
    sv.add_argument(
        "--token-file", help="file holding the token that lets a submission be stored (without it: read-only)"
    )
    sv.add_argument(
        "--max-upload", type=_mebibytes, default=64 * 2**20, help="largest upload in MiB (default 64)", metavar="MIB"
    )
    sv.add_argument(
        "--job-time-limit", type=POSITIVE, default=600.0, help="seconds a job may run before it fails (default 600)"
    )
    sv.add_argument(
        "--state-dir", help="folder for job records and the viewer's meshes (default: STORE.web beside the store)"
    )
    sv.set_defaults(func=cmd_serve)


def listening_socket(host: str, port: int) -> socket.socket:
    """The bound TCP socket the service listens on (port 0: any free one).

    Made with ``IPPROTO_TCP`` named: asyncio sets ``TCP_NODELAY`` only on sockets that say so, and without
    it Nagle's algorithm and the client's delayed ACK hold every keep-alive response 40 ms.
    """
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM, socket.IPPROTO_TCP)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.bind((host, port))
    return sock


def cmd_serve(args: argparse.Namespace) -> int:
    """``shapedna serve``: run until interrupted."""
    from .._optional import require
    from ..web import Service, ServiceConfig, create_app

    uvicorn = require("uvicorn", extra="web", purpose="the web service")
    config = ServiceConfig(
        db=args.db,
        state_dir=Path(args.state_dir) if args.state_dir else None,
        token_file=Path(args.token_file) if args.token_file else None,
        jobs=args.jobs,
        queue_size=args.queue,
        max_upload=args.max_upload,
        time_limit=args.job_time_limit,
        scheduler=args.scheduler,
    )
    app = create_app(config, Service(config))  # a bad store or token file: one line, before serving
    sock = listening_socket(args.host, args.port)
    host, port = sock.getsockname()[:2]
    mode = "stores with the token" if args.token_file else "read-only"
    print(f"shapedna serve: http://{host}:{port}/ (store {args.db}; {mode})", flush=True)
    server = uvicorn.Server(uvicorn.Config(app, log_level="warning", lifespan="on"))
    server.run(sockets=[sock])
    print("shapedna serve: stopped", file=sys.stderr)
    return 0

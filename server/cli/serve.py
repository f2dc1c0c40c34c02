"""``alan serve``: the lab (dashboard and API on one port, the Viser view on another)."""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "serve",
        help="run the lab: dashboard and API, worker threads, the Viser view",
        description="Serve the dashboard and the API (http://HOST:PORT, API under /api) and the Viser view "
        "(http://HOST:VISER_PORT). Binds 127.0.0.1 unless told otherwise. Settings not given here come "
        "from ALAN_DATA, ALAN_DB_URL, ALAN_WORKERS, ALAN_CORS_ORIGINS.",
    )
    parser.add_argument("--host", default=None, help="interface to bind (default 127.0.0.1 or ALAN_HOST)")
    parser.add_argument("--port", type=int, default=None, help="dashboard and API port (default 8000)")
    parser.add_argument("--viser-port", type=int, default=None, help="Viser view port (default 8080)")
    parser.add_argument("--workers", type=int, default=None, help="job worker threads (default 2)")
    parser.add_argument("--no-viser", action="store_true", help="do not start the Viser view")
    parser.set_defaults(handler=_handle)


LOOPBACK = ("127.0.0.1", "::1", "localhost")


def plain_http_warning(host: str) -> str | None:
    """What ``alan serve`` says at start when it listens beyond loopback: plain HTTP carries the operator
    tokens and the session cookie in clear; put a TLS-terminating reverse proxy in front (docs/server.md)."""
    if host in LOOPBACK or host.startswith("127."):
        return None
    return (
        f"WARNING: serving plain HTTP on {host}, beyond loopback: operator tokens and session cookies cross the "
        "network unencrypted. Bind 127.0.0.1 and put a reverse proxy that terminates TLS in front of it, e.g. "
        "Caddy: `caddy reverse-proxy --from lab.example.org --to 127.0.0.1:8000` (see 'Serving beyond "
        "loopback' in docs/server.md for nginx and Caddy configurations)."
    )


def _handle(args: argparse.Namespace) -> int:
    import logging
    import sys

    import uvicorn

    from server.app import create_app
    from server.settings import Settings

    overrides = {
        name: value
        for name, value in (
            ("host", args.host),
            ("port", args.port),
            ("viser_port", args.viser_port),
            ("workers", args.workers),
        )
        if value is not None
    }
    if args.no_viser:
        overrides["viser_enabled"] = False
    settings = Settings.from_env(**overrides)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    print(f"ALAN Lab on http://{settings.host}:{settings.port} (data: {settings.data_dir})", flush=True)
    warning = plain_http_warning(settings.host)
    if warning is not None:
        print(warning, file=sys.stderr, flush=True)
    uvicorn.run(create_app(settings), host=settings.host, port=settings.port, log_level="info")
    return 0

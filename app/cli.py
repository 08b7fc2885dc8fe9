"""`agv-planner serve` (one uvicorn worker: the state is in memory),
`agv-planner export-openapi` (the OpenAPI document, as committed in openapi/openapi.json)
and `agv-planner vda5050` (the VDA 5050 master-control bridge, app/vda5050/)."""

from __future__ import annotations

import argparse
import json
import os
import socket
import sys
from pathlib import Path
from typing import Any

import uvicorn
from fastapi import FastAPI

from app.settings import Settings

__all__ = ["Server", "main", "openapi_text"]

DEFAULT_OPENAPI = Path("openapi") / "openapi.json"


class Server(uvicorn.Server):
    """uvicorn's server, ending the app's event streams first when it shuts down (uvicorn
    waits for open connections, and an event stream never ends by itself)."""

    def __init__(self, config: uvicorn.Config, app: FastAPI) -> None:
        super().__init__(config)
        self._app = app

    async def shutdown(self, sockets: list[socket.socket] | None = None) -> None:
        state = self._app.state.agv
        state.ready = False
        state.streams.close_all()
        await super().shutdown(sockets)


def openapi_text(app: FastAPI | None = None) -> str:
    """The OpenAPI document, stable byte for byte: sorted keys, two-space indent."""
    if app is None:
        from app.main import create_app

        app = create_app(Settings(demo_map=False))
    doc: dict[str, Any] = app.openapi()
    return json.dumps(doc, indent=2, sort_keys=True, ensure_ascii=False) + "\n"


def _serve(args: argparse.Namespace) -> int:
    from app.api.logs import configure as configure_logs
    from app.main import create_app
    from app.storage import StateUnreadable

    overrides: dict[str, Any] = {}
    if args.host is not None:
        overrides["host"] = args.host
    if args.port is not None:
        overrides["port"] = args.port
    if args.no_demo_map:
        overrides["demo_map"] = False
    if args.log_level is not None:
        overrides["log_level"] = args.log_level
    settings = Settings(**overrides)
    configure_logs(settings.log_level)
    try:
        app = create_app(settings)
    except StateUnreadable as exc:
        print(f"agv-planner: {exc}", file=sys.stderr)
        return 2
    # JSON lines (app/api/logs.py); uvicorn's own access log is replaced by agv.access.
    config = uvicorn.Config(app, host=settings.host, port=settings.port,
                            log_level=settings.log_level, workers=1, log_config=None,
                            access_log=False, timeout_graceful_shutdown=10)
    server = Server(config, app)
    server.run()
    return 0


def _export(args: argparse.Namespace) -> int:
    text = openapi_text()
    if args.output == "-":
        sys.stdout.write(text)
        return 0
    path = Path(args.output)
    if args.check:
        current = path.read_text(encoding="utf-8") if path.exists() else ""
        if current != text:
            print(f"{path} is out of date: run `agv-planner export-openapi`", file=sys.stderr)
            return 1
        print(f"{path} is up to date")
        return 0
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    print(f"wrote {path}")
    return 0


def _vda5050(args: argparse.Namespace) -> int:
    import logging
    import signal

    from app.vda5050.bridge import Bridge, BridgeConfig, parse_broker

    logging.basicConfig(level=args.log_level.upper(),
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    # httpx logs every request at INFO: the bridge's own lines say what matters.
    logging.getLogger("httpx").setLevel(logging.WARNING)
    try:
        parse_broker(args.broker)
    except ValueError as exc:
        print(f"agv-planner vda5050: {exc}", file=sys.stderr)
        return 2
    bridge = Bridge(BridgeConfig(args.api, args.broker, args.interface_name, args.api_key))
    # A clean stop on SIGTERM too (a supervisor's stop): the loop ends, MQTT disconnects.
    signal.signal(signal.SIGTERM, lambda *_: bridge.stop())
    signal.signal(signal.SIGINT, lambda *_: bridge.stop())
    bridge.run()
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="agv-planner",
        description="Conflict-free route planning for warehouse AGVs (see README.md). "
        "Settings come from AGV_* environment variables; options override them.")
    sub = parser.add_subparsers(dest="command", required=True)
    serve = sub.add_parser("serve", help="run the service (one uvicorn worker)")
    serve.add_argument("--host", help="interface to bind (AGV_HOST, default 127.0.0.1)")
    serve.add_argument("--port", type=int, help="TCP port (AGV_PORT, default 8000)")
    serve.add_argument("--log-level", help="uvicorn log level (AGV_LOG_LEVEL, default info)")
    serve.add_argument("--no-demo-map", action="store_true",
                       help="do not preload the paper-8x8 map (AGV_DEMO_MAP=false)")
    serve.set_defaults(func=_serve)
    export = sub.add_parser("export-openapi", help="write the OpenAPI document")
    export.add_argument("--output", "-o", default=str(DEFAULT_OPENAPI),
                        help="file to write, or - for stdout (default openapi/openapi.json)")
    export.add_argument("--check", action="store_true",
                        help="exit 1 if the file differs from the app's document")
    export.set_defaults(func=_export)
    vda = sub.add_parser("vda5050", help="run the VDA 5050 master-control bridge (MQTT)")
    vda.add_argument("--api", required=True,
                     help="the service's base URL, e.g. http://127.0.0.1:8000 (several, "
                     "comma-separated: the next is used when one cannot be reached)")
    vda.add_argument("--broker", required=True, help="the MQTT broker, mqtt://HOST:PORT")
    vda.add_argument("--interface-name", default="uagv",
                     help="VDA 5050 interface name, the topics' first level (default uagv)")
    vda.add_argument("--api-key", default=os.environ.get("AGV_API_KEY"),
                     help="the service's API key (default: AGV_API_KEY)")
    vda.add_argument("--log-level", default="info", help="log level (default info)")
    vda.set_defaults(func=_vda5050)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    result: int = args.func(args)
    return result


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

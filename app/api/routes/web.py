"""`/`: the web view (app/static/index.html; its assets are mounted at /static)."""

from __future__ import annotations

from pathlib import Path

from fastapi import APIRouter
from fastapi.responses import FileResponse, HTMLResponse, Response

router = APIRouter(tags=["web"])

STATIC_DIR = Path(__file__).resolve().parents[2] / "static"

PLACEHOLDER = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>agv-planner</title></head>
<body><h1>agv-planner</h1>
<p>The web view is not installed. The API is at <a href="/docs">/docs</a>;
maps: <a href="/v1/maps">/v1/maps</a>.</p></body></html>
"""


@router.get(
    "/",
    operation_id="web_page",
    response_description="The page.",
    summary="The web view",
    description="The page that shows the maps, routes and reserved time windows, live. "
    "Never needs an API key (the page asks for one when the service has keys).",
    response_class=HTMLResponse,
    responses={200: {"content": {"text/html": {}}, "description": "The page."}},
)
def web_page() -> Response:
    index = STATIC_DIR / "index.html"
    if index.is_file():
        return FileResponse(index, media_type="text/html")
    return HTMLResponse(PLACEHOLDER)

"""Swagger UI and ReDoc work without internet: their assets come from the service itself."""

from __future__ import annotations

import re

from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings


def test_docs_pages_load_only_local_assets() -> None:
    client = TestClient(create_app(Settings(demo_map=False)))
    for page in ("/docs", "/redoc"):
        html = client.get(page)
        assert html.status_code == 200
        urls = re.findall(r"""(?:src|href)=["']([^"']+)["']""", html.text)
        urls += re.findall(r"""url:\s*['"]([^'"]+)['"]""", html.text)
        assert urls, page
        for url in urls:
            assert not url.startswith(("http://", "https://", "//")), f"{page} loads {url}"
            if url.startswith("/docs-assets/"):
                assert client.get(url).status_code == 200, url

"""The dashboard's static files: plotly.js compressed for browsers that take gzip, the favicon."""

from __future__ import annotations

from server.web import PLOTLY_JS


def test_plotly_is_served_gzipped_to_browsers_that_accept_it(client):
    plain = PLOTLY_JS.read_bytes()
    zipped = client.get("/vendor/plotly.min.js", headers={"Accept-Encoding": "gzip, deflate, br"})
    assert zipped.status_code == 200 and zipped.headers["content-encoding"] == "gzip"
    assert zipped.headers["vary"] == "Accept-Encoding" and zipped.headers["content-type"].startswith("text/javascript")
    assert int(zipped.headers["content-length"]) < len(plain) / 3
    assert zipped.content == plain  # httpx decodes it: the same script
    raw = client.get("/vendor/plotly.min.js", headers={"Accept-Encoding": "identity"})
    assert "content-encoding" not in raw.headers and raw.content == plain


def test_the_favicon_is_an_svg(client):
    icon = client.get("/favicon.ico")
    assert icon.status_code == 200 and icon.headers["content-type"] == "image/svg+xml"
    assert icon.content.startswith(b"<svg")
    page = client.get("/")
    assert 'rel="icon" href="favicon.svg"' in page.text
    assert client.get("/favicon.svg").status_code == 200

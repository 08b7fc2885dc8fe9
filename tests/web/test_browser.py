"""The web view at `/`, driven in real headless Chromium (Debian's package) against a real
uvicorn: the route form, the map and the Gantt chart, the time slider, live updates in a
second window, the API-key prompt, and the redraw time on the 161×63 warehouse map with
100 routes. Screenshots go to tests/artifacts/ (ignored by git).
"""

from __future__ import annotations

import json
import statistics
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from tests.support.serving import ServiceProcess

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                 "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync"]
ARTIFACTS = ROOT / "tests" / "artifacts"
WAREHOUSE = ROOT.parent / "shared" / "maps" / "warehouse-10-20-10-2-1.map"
VIEWPORT = {"width": 1440, "height": 900}

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(not Path(CHROMIUM).exists(),
                       reason=f"{CHROMIUM} is missing (apt-get install chromium)"),
]
playwright_api = pytest.importorskip("playwright.sync_api")


# -- a real server ------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def servers() -> Iterator[dict[str, ServiceProcess]]:
    """An open service and one with API keys, started side by side."""
    both = {"open": ServiceProcess(),
            "keyed": ServiceProcess(env={"AGV_API_KEYS": "k-right,k-other"})}
    try:
        yield both
    finally:
        for s in both.values():
            s.stop()


@pytest.fixture(scope="module")
def server(servers: dict[str, ServiceProcess]) -> str:
    return servers["open"].wait()


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    with playwright_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            yield b
        finally:
            b.close()


class Console:
    """Console errors and uncaught exceptions of a page."""

    def __init__(self, page: Any) -> None:
        self.errors: list[str] = []
        page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: self.errors.append(f"uncaught: {e}"))


def open_page(browser: Any, url: str) -> tuple[Any, Any, Console]:
    context = browser.new_context(viewport=VIEWPORT)
    page = context.new_page()
    console = Console(page)
    page.goto(url)
    return context, page, console


def wait_ready(page: Any, live: bool = True) -> None:
    page.wait_for_function("window.__ready === true", timeout=20_000)
    if live:
        page.wait_for_selector("#live.live--on", timeout=10_000)


def set_time(page: Any, t: float) -> None:
    page.evaluate("t => { const s = document.querySelector('#slider'); s.value = String(t);"
                  " s.dispatchEvent(new Event('input', {bubbles: true})); }", t)


def node_point(page: Any, x: float, y: float) -> tuple[float, float]:
    """Screen position of map point (x, y) (the SVG draws y downwards, so it is -y there)."""
    p = page.evaluate("([x, y]) => { const m = document.querySelector('#map').getScreenCTM();"
                      " const q = new DOMPoint(x, -y).matrixTransform(m); return [q.x, q.y]; }",
                      [x, y])
    return float(p[0]), float(p[1])


def marker(page: Any, agv: str) -> str:
    """Where an AGV's marker is drawn, and which way it points."""
    g = f'#layer-agvs g.agv[data-agv="{agv}"]'
    return (f'{page.get_attribute(g, "transform")} '
            f'{page.get_attribute(f"{g} g.agv-rot", "transform")}')


def event_redraws(page: Any) -> int:
    return int(page.evaluate("window.__redraws.byReason.event || 0"))


# -- the page on the demo map -------------------------------------------------------------------
def test_page_requests_draws_animates_and_updates_live(server: str, browser: Any) -> None:
    ctx1, page, console = open_page(browser, f"{server}/")
    wait_ready(page)
    assert "AGV route planner" in page.title()
    assert page.input_value("#map-select") == "paper-8x8"
    # The favicon is there and served.
    icon = page.get_attribute('link[rel="icon"]', "href")
    assert icon and httpx.get(f"{server}/{icon}").status_code == 200
    # The map to scale: 64 nodes with their ids, lanes between them.
    assert page.locator("#layer-labels text.node-label").count() == 64
    assert page.locator("#layer-static path.lanes").count() == 1

    # A second window on the same map, listening.
    ctx2, other, console2 = open_page(browser, f"{server}/#map=paper-8x8")
    wait_ready(other)

    # Request a route through the form; pick the goal on the map.
    page.fill("#f-agv", "W1")
    page.fill("#f-start", "1")
    page.click('button.pick[data-pick="goal"]')
    x, y = node_point(page, 7.0, 0.0)  # node 64: column 7, bottom row
    page.mouse.click(x, y)
    assert page.input_value("#f-goal") == "64"
    page.fill("#f-time", "0")
    page.select_option("#f-heading-grid", "N")
    page.select_option("#f-algorithm", "sipp")
    page.select_option("#f-heuristic", "exact")
    page.click("#f-submit")
    page.wait_for_selector(".result--ok", timeout=10_000)
    result = page.inner_text("#form-result")
    assert "Route committed for W1" in result and "1 → 64" in result

    # The route is drawn, the AGV listed, and the Gantt chart has its bars.
    # (Attached, not "visible": the released part may be a straight line, an empty box.)
    page.wait_for_selector('#layer-routes g.route[data-agv="W1"] path.route-line',
                           state="attached")
    page.wait_for_function("Number(document.querySelector('#gantt-svg').dataset.bars) > 0")
    assert page.locator("#gantt-svg rect.g-bar").count() >= 5
    assert page.locator('#routes .agv-row[data-agv="W1"]').count() == 1

    # The slider moves the AGV: at the start it stands at node 1 (rotating N → E first,
    # since it was asked to start heading N), later it is somewhere else.
    route = httpx.get(f"{server}/v1/maps/paper-8x8/routes/W1").json()
    t_start, t_end = route["start_time"], route["arrival_time"]
    set_time(page, t_start + 0.3)
    at_start = marker(page, "W1")
    status_start = page.inner_text('#routes .agv-row[data-agv="W1"] .agv-status')
    assert "rotating" in status_start or "waiting" in status_start, status_start
    page.screenshot(path=str(ARTIFACTS / "web-start.png"))
    set_time(page, (t_start + t_end) / 2)
    mid = marker(page, "W1")
    assert mid != at_start
    page.focus("#slider")
    page.keyboard.press("End")
    assert marker(page, "W1") not in (at_start, mid)
    assert "parked at node 64" in page.inner_text('#routes .agv-row[data-agv="W1"] .agv-status')

    # Play runs the clock forward (at 5×); pause stops it.
    set_time(page, t_start)
    page.select_option("#speed", "5")
    page.click("#play")
    page.wait_for_timeout(700)
    page.click("#play")
    paused_at = float(page.evaluate("Number(document.querySelector('#slider').value)"))
    assert paused_at > t_start + 1.0
    assert marker(page, "W1") != at_start
    page.wait_for_timeout(200)
    assert float(page.evaluate("Number(document.querySelector('#slider').value)")) == paused_at
    set_time(page, (t_start + t_end) / 2)
    page.screenshot(path=str(ARTIFACTS / "web-route.png"))

    # The second window saw the event and drew the route without a reload.
    other.wait_for_selector('#events li[data-type="route.committed"]', timeout=10_000)
    other.wait_for_selector('#layer-routes g.route[data-agv="W1"]')
    other.wait_for_function("Number(document.querySelector('#gantt-svg').dataset.bars) > 0")
    assert "W1" in other.inner_text("#events")

    # Clicking a node lists its windows: a node halfway along the route.
    steps = [s["node"] for s in route["steps"]]
    half = steps[len(steps) // 2]
    x, y = node_point(page, float((half - 1) % 8), float(7 - (half - 1) // 8))
    page.mouse.click(x, y)
    page.wait_for_selector("#node-info table.win-table")
    assert page.text_content("#node-title") == f"Node {half}"
    assert "W1" in page.inner_text("#node-info")

    # Idle AGVs and holds show up live too.
    httpx.put(f"{server}/v1/maps/paper-8x8/agvs/IDLE1", json={"node": 43}).raise_for_status()
    httpx.post(f"{server}/v1/maps/paper-8x8/reservations",
               json={"agv_id": "forklift-3", "node": 20, "start": 0.0, "end": 25.0}
               ).raise_for_status()
    for p in (page, other):
        p.wait_for_selector('#layer-holds g.idle[data-agv="IDLE1"]')
        p.wait_for_selector("#layer-holds rect.hold-mark")

    # Mark progress: W1 reached that node; what lies behind is released, the other window
    # gets the event.
    page.click('#routes .agv-row[data-agv="W1"] [data-act="progress"]')
    row = page.locator('#routes .agv-row[data-agv="W1"]')
    row.locator('select[data-role="progress-node"]').select_option(str(steps.index(half)))
    row.locator('[data-act="progress-node"]').click()
    other.wait_for_selector('#events li[data-type="progress"]', timeout=10_000)
    page.wait_for_selector("#toast:not([hidden])")
    assert "released" in page.inner_text("#toast")
    left = httpx.get(f"{server}/v1/maps/paper-8x8/reservations", params={"agv_id": "W1"}).json()
    behind = set(steps[: steps.index(half)])
    assert left["items"] and all(w["node"] not in behind for w in left["items"])
    page.screenshot(path=str(ARTIFACTS / "web-progress.png"))
    other.screenshot(path=str(ARTIFACTS / "web-second-window.png"))

    # Release the route: both windows drop it.
    page.click('#routes .agv-row[data-agv="W1"] [data-act="release"]')
    for p in (page, other):
        p.wait_for_selector('#layer-routes g.route[data-agv="W1"]', state="detached")
    other.wait_for_selector('#events li[data-type="route.released"]')

    assert console.errors == [], console.errors
    assert console2.errors == [], console2.errors

    # A refused request is shown in words (the 4xx it logs is expected here).
    page.fill("#f-agv", "W2")
    page.fill("#f-start", "1")
    page.fill("#f-goal", "999")
    page.click("#f-submit")
    page.wait_for_selector(".result--err", timeout=10_000)
    err = page.inner_text("#form-result")
    assert "999" in err, err
    page.screenshot(path=str(ARTIFACTS / "web-error.png"))
    assert all("status of 4" in e for e in console.errors), console.errors
    ctx1.close()
    ctx2.close()


def test_page_asks_for_an_api_key(servers: dict[str, ServiceProcess], browser: Any) -> None:
    url = servers["keyed"].wait()
    ctx, page, _ = open_page(browser, f"{url}/")
    dialog = page.locator("#key-dialog")
    dialog.wait_for(state="visible", timeout=10_000)
    assert "API key" in page.inner_text("#key-reason")
    page.screenshot(path=str(ARTIFACTS / "web-api-key.png"))
    page.fill("#key-input", "k-wrong")
    page.keyboard.press("Enter")
    page.wait_for_function(
        "document.querySelector('#key-dialog').open && "
        "document.querySelector('#key-reason').textContent.includes('refused')")
    page.fill("#key-input", "k-right")
    page.keyboard.press("Enter")
    wait_ready(page)  # the map loads and the events stream (?access_token=) is live
    assert page.input_value("#map-select") == "paper-8x8"
    assert page.evaluate("sessionStorage.getItem('agv-planner.api-key')") == "k-right"
    # The key goes with the form's request too.
    page.fill("#f-agv", "K1")
    page.fill("#f-start", "1")
    page.fill("#f-goal", "3")
    page.fill("#f-time", "0")
    page.click("#f-submit")
    page.wait_for_selector(".result--ok", timeout=10_000)
    page.wait_for_selector('#events li[data-type="route.committed"]', timeout=10_000)
    ctx.close()


# -- the 161×63 warehouse map with 100 routes -----------------------------------------------------
def _warehouse() -> tuple[int, int, list[str]]:
    lines = WAREHOUSE.read_text().splitlines()
    i = next(k for k, line in enumerate(lines) if line.strip().lower() == "map")
    head = dict(line.split()[:2] for line in lines[:i] if len(line.split()) >= 2)
    h, w = int(head["height"]), int(head["width"])
    return h, w, lines[i + 1: i + 1 + h]


@pytest.mark.slow
@pytest.mark.skipif(not WAREHOUSE.exists(), reason=f"{WAREHOUSE} is not there")
def test_redraw_after_an_event_under_100ms_on_the_warehouse_map(server: str,
                                                                browser: Any) -> None:
    h, w, rows = _warehouse()
    free = {(x, y) for y in range(h) for x in range(w) if rows[y][x] in ".G"}
    blocked = [y * w + x + 1 for y in range(h) for x in range(w) if (x, y) not in free]

    def node(x: int, y: int) -> int:
        return y * w + x + 1

    api = httpx.Client(base_url=server, timeout=30)
    map_id = "warehouse-10-20-10-2-1"
    r = api.post("/v1/maps", json={"id": map_id, "grid": {"rows": h, "cols": w,
                                                          "blocked_nodes": blocked}})
    assert r.status_code == 201, r.text
    # 100 routes through the aisles (the rows free from one side to the other), five an aisle,
    # alternating direction; each one parks beyond the others' paths.
    aisles = [y for y in range(h) if all((x, y) in free for x in range(1, w - 1))]
    committed = 0
    for a, y in enumerate(aisles):
        for j in range(5):
            if committed == 100:
                break
            xs, xg = 2 + 4 * j, w - 21 + 4 * j
            if a % 2:
                xs, xg = w - 1 - xs, w - 1 - xg
            r = api.post(f"/v1/maps/{map_id}/routes", json={
                "agv_id": f"AGV{committed + 1}", "start": node(xs, y), "goal": node(xg, y),
                "start_time": 0.0, "heuristic": "manhattan"})
            assert r.status_code == 201, r.text
            committed += 1
    assert committed == 100
    windows = len(api.get(f"/v1/maps/{map_id}/reservations").json()["items"])

    ctx, page, console = open_page(browser, f"{server}/#map={map_id}")
    wait_ready(page)
    page.wait_for_function("window.__redraws.count > 0 && "
                           "document.querySelectorAll('#layer-routes g.route').length === 100")
    assert page.input_value("#map-select") == map_id

    # Changes of every kind, each one an event; time the redraw each one causes.
    # Spare nodes on a side row, off every route.
    y_spare = next(y for y in range(1, h) if y not in aisles
                   and all((3 + 2 * k, y) in free for k in range(8)))
    spare = [(3 + 2 * k, y_spare) for k in range(8)]
    holds: list[str] = []
    measured: list[dict[str, Any]] = []

    def change(what: str, fn: Any) -> None:
        before = event_redraws(page)
        fn()
        page.wait_for_function(f"(window.__redraws.byReason.event || 0) > {before}",
                               timeout=10_000)
        measured.append({"event": what, "redraw_ms": page.evaluate("window.__lastEventRedrawMs"),
                         "phases": page.evaluate("window.__redraws.phases")})

    for k in range(3):
        x, y = spare[k]
        change("hold.added", lambda x=x, y=y, k=k: holds.append(api.post(
            f"/v1/maps/{map_id}/reservations",
            json={"agv_id": f"forklift-{k}", "node": node(x, y), "start": 10.0 + k,
                  "end": 60.0 + k}).json()["id"]))
    change("hold.removed", lambda: api.delete(f"/v1/maps/{map_id}/reservations/{holds[0]}"))
    x0, y0 = spare[4]
    x1, y1 = spare[5]
    change("route.committed", lambda: api.post(f"/v1/maps/{map_id}/routes", json={
        "agv_id": "AGV101", "start": node(x0, y0), "goal": node(x1, y1), "start_time": 0.0}
    ).raise_for_status())
    change("progress", lambda: api.post(f"/v1/maps/{map_id}/agvs/AGV1/progress",
                                        json={"time": 20.0}).raise_for_status())
    change("route.released", lambda: api.delete(f"/v1/maps/{map_id}/routes/AGV2"))

    times = [m["redraw_ms"] for m in measured]
    report = {"map": map_id, "routes": 100, "windows": windows, "redraws": measured,
              "max_ms": max(times), "median_ms": statistics.median(times),
              "event_to_paint_ms": page.evaluate("window.__lastEventToPaintMs")}
    (ARTIFACTS / "redraw-warehouse.json").write_text(json.dumps(report, indent=2))
    print(f"\nredraw after an event, {map_id}, 100 routes, {windows} windows: "
          f"median {report['median_ms']:.1f} ms, max {report['max_ms']:.1f} ms")

    set_time(page, 40.0)
    page.screenshot(path=str(ARTIFACTS / "web-warehouse.png"))
    # Zoomed in, the node ids show.
    page.mouse.move(300, 250)
    for _ in range(3):
        page.mouse.wheel(0, -300)
        page.wait_for_timeout(40)
    page.wait_for_timeout(200)
    assert page.locator("#layer-labels text.node-label").count() > 0
    page.screenshot(path=str(ARTIFACTS / "web-warehouse-zoom.png"))
    assert console.errors == [], console.errors
    assert max(times) < 100, report
    ctx.close()
    api.close()


# -- execution on a confirmed map ---------------------------------------------------------------
def test_page_shows_release_waits_blocks_and_reports_delays(server: str, browser: Any) -> None:
    """README tour step 5's scene: the released part of a route apart from its horizon, who
    waits for whom, a pending hold; a breakdown reported with the row's buttons blocks the
    AGV behind, the repair unblocks it."""
    base = f"{server}/v1/maps/hall-web"
    httpx.post(f"{server}/v1/maps", json={"id": "hall-web", "grid": {"rows": 8, "cols": 8},
                                          "execution": "confirmed"}).raise_for_status()
    for agv, start, goal in (("A", 11, 16), ("B", 9, 14)):
        httpx.post(f"{base}/routes", json={"agv_id": agv, "start": start, "goal": goal,
                                           "start_time": 0, "start_heading": "E"}
                   ).raise_for_status()
    ctx, page, console = open_page(browser, f"{server}/#map=hall-web")
    wait_ready(page)
    row_a = page.locator('#routes .agv-row[data-agv="A"]')
    row_b = page.locator('#routes .agv-row[data-agv="B"]')
    # A is released up to step 3 of 5: its horizon is drawn apart. B waits for A at 11.
    page.wait_for_selector('#layer-routes g.route[data-agv="A"] path.route-horizon',
                           state="attached")  # a straight line: an empty box
    assert "released to step 3 of 5" in row_a.inner_text()
    assert "waits for A at node 11" in row_b.locator(".tag--wait").inner_text()
    assert page.locator('#layer-routes g.route[data-agv="B"] path.route-wait').count() == 1

    # A pending hold behind both, drawn as pending.
    httpx.post(f"{base}/reservations", json={"agv_id": "crew", "node": 12, "start": 30,
                                             "end": 40}).raise_for_status()
    page.wait_for_selector("#layer-holds rect.hold-mark.pending", state="attached")

    # A reaches 12 (its report, through the row's Progress), then breaks down there.
    set_time(page, 1.25)
    row_a.locator('[data-act="progress"]').click()
    row_a.locator('select[data-role="progress-node"]').select_option("1")
    row_a.locator('[data-act="progress-node"]').click()
    page.wait_for_selector("#toast:not([hidden])")
    assert httpx.get(f"{base}/routes/A").json()["reported"] == 1
    row_a.locator('[data-act="delay"]').click()
    row_a.locator('[data-act="breakdown"]').click()
    page.wait_for_selector('#routes .agv-row[data-agv="B"] .tag--blocked')
    assert row_a.locator(".tag--blocked").count() == 1
    assert page.locator('#layer-routes g.route[data-agv="B"] circle.route-blocked').count() == 1
    assert httpx.get(f"{base}/routes/B").json()["blocked"]["by"] == {"node": 12,
                                                                   "agv_id": "A"}
    page.screenshot(path=str(ARTIFACTS / "web-breakdown.png"))

    # Repaired at the slider's time: nobody is blocked any more.
    set_time(page, 20.0)
    row_a.locator('[data-act="delay"]').click()
    row_a.locator('[data-act="repaired"]').click()
    page.wait_for_selector('#routes .agv-row[data-agv="B"] .tag--blocked', state="detached")
    assert httpx.get(f"{base}/routes/B").json()["blocked"] is None
    assert console.errors == [], console.errors
    ctx.close()


# -- closures -----------------------------------------------------------------------------------
def grid_xy(n: int, cols: int = 8, rows: int = 8) -> tuple[float, float]:
    """Map coordinates of node n of a grid of spacing 1 (1 = top left, row by row)."""
    return float((n - 1) % cols), float(rows - 1 - (n - 1) // cols)


def test_page_closes_and_reopens_lanes_and_nodes(server: str, browser: Any) -> None:
    """Issue 13, item 2: in "Close…" mode a click on a lane and on a node opens the confirm
    form, which closes it; both are drawn and listed, a second window sees them live, a
    click on a closed lane (in any mode) reopens it, the list's button reopens the node,
    and a refusal is shown in words."""
    base = f"{server}/v1/maps/hall-close"
    httpx.post(f"{server}/v1/maps", json={"id": "hall-close", "grid": {"rows": 8, "cols": 8}}
               ).raise_for_status()
    httpx.post(f"{base}/routes", json={"agv_id": "A", "start": 1, "goal": 8, "start_time": 0}
               ).raise_for_status()
    ctx, page, console = open_page(browser, f"{server}/#map=hall-close")
    wait_ready(page)
    ctx2, other, console2 = open_page(browser, f"{server}/#map=hall-close")
    wait_ready(other)
    pop = page.locator("#closure-pop")

    # Close mode on; a click on the middle of lane 17–18 opens the form for that lane.
    page.click("#close-mode")
    assert page.get_attribute("#close-mode", "aria-pressed") == "true"
    assert page.is_visible("#close-hint")
    (x17, y17), (x18, _) = grid_xy(17), grid_xy(18)
    page.mouse.click(*node_point(page, (x17 + x18) / 2, y17))
    pop.wait_for(state="visible")
    assert "Close lane 17–18" in pop.inner_text()
    pop.locator('input[name="reason"]').fill("spill")
    pop.locator('input[name="from"]').fill("0")  # the map's times (empty: the server's now)
    pop.locator('[data-act="close"]').click()
    page.wait_for_selector('#layer-closures g.closure-lane[data-lane="17|18"]', state="attached")
    pop.wait_for(state="hidden")
    page.wait_for_selector("#closures .closure-row")
    assert "lane 17–18" in page.inner_text("#closures") and "spill" in page.inner_text("#closures")

    # A node, by the keyboard once the form is open: the reason, Tab, the start, Enter.
    page.mouse.click(*node_point(page, *grid_xy(36)))
    pop.wait_for(state="visible")
    assert "Close node 36" in pop.inner_text()
    page.keyboard.type("maintenance")
    page.keyboard.press("Tab")
    page.keyboard.type("2")
    page.keyboard.press("Enter")
    page.wait_for_selector('#layer-closures g.closure-node[data-node="36"]', state="attached")
    page.wait_for_function("document.querySelectorAll('#closures .closure-row').length === 2")
    assert page.inner_text("#closure-count") == "2"
    items = httpx.get(f"{base}/closures").json()["items"]
    assert sorted((tuple(map(tuple, c["lanes"])), tuple(c["nodes"])) for c in items) == [
        ((), (36,)), (((17, 18),), ())], items
    by_what = {("node" if c["nodes"] else "lane"): c for c in items}
    assert by_what["lane"]["reason"] == "spill" and by_what["lane"]["start"] == 0
    assert by_what["node"]["start"] == 2 and by_what["node"]["end"] is None
    # Pending or active, the map says which.
    for c in items:
        sel = f'#layer-closures g.closure[data-closure="{c["id"]}"]'
        assert page.locator(f"{sel}.pending").count() == (c["state"] == "pending"), c
    # A closed node's window (kind "closure") in the Gantt chart, distinct from holds.
    at36 = httpx.get(f"{base}/reservations", params={"node": 36}).json()["items"]
    kinds = {w["kind"] for w in at36}
    if "closure" in kinds:
        page.wait_for_selector("#gantt-svg rect.g-bar.closure", state="attached")
    page.screenshot(path=str(ARTIFACTS / "web-closures.png"))

    # The second window got both live.
    other.wait_for_selector('#layer-closures g.closure-node[data-node="36"]', state="attached")
    other.wait_for_selector('#layer-closures g.closure-lane[data-lane="17|18"]', state="attached")
    other.wait_for_selector('#events li[data-type="closure.added"]', state="attached")

    # Esc ends the mode; a click on the closed lane still offers to reopen it.
    page.keyboard.press("Escape")
    assert page.get_attribute("#close-mode", "aria-pressed") == "false"
    page.mouse.click(*node_point(page, (x17 + x18) / 2, y17))
    pop.wait_for(state="visible")
    assert "Lane 17–18 is closed" in pop.inner_text()
    page.screenshot(path=str(ARTIFACTS / "web-closure-reopen.png"))
    pop.locator("[data-reopen]").click()
    page.wait_for_selector("#layer-closures g.closure-lane", state="detached")
    page.wait_for_function("document.querySelectorAll('#closures .closure-row').length === 1")
    other.wait_for_selector("#layer-closures g.closure-lane", state="detached")

    # The list's button reopens the node.
    page.click("#closures [data-reopen]")
    page.wait_for_selector("#layer-closures g.closure", state="detached")
    assert "Nothing closed" in page.inner_text("#closures")
    assert httpx.get(f"{base}/closures").json()["items"] == []
    other.wait_for_selector("#layer-closures g.closure", state="detached")

    # Another client closes node 5, on A's route, re-planning it: the page shows it live,
    # with the AGV it affects; the node panel's button reopens it.
    r = httpx.post(f"{base}/closures", json={"nodes": [5], "start": 0, "replan": True,
                                              "reason": "forklift"})
    assert r.status_code == 201, r.text
    c5 = r.json()
    page.wait_for_selector(f'#closures .closure-row[data-closure="{c5["id"]}"]')
    assert "affects A" in page.inner_text("#closures")
    page.wait_for_selector('#layer-closures g.closure-node[data-node="5"]', state="attached")
    page.mouse.click(*node_point(page, *grid_xy(5)))
    pop.wait_for(state="visible")
    assert "Node 5 is closed" in pop.inner_text()
    page.keyboard.press("Escape")  # closes the offer only
    pop.wait_for(state="hidden")
    page.wait_for_selector(f'#node-info [data-reopen="{c5["id"]}"]')
    page.click(f'#node-info [data-reopen="{c5["id"]}"]')
    page.wait_for_selector("#layer-closures g.closure", state="detached")
    assert httpx.get(f"{base}/closures").json()["items"] == []
    assert console.errors == [], console.errors
    assert console2.errors == [], console2.errors

    # Typed in the panel: a node the map does not have is refused (422), in words.
    page.fill("#closure-target", "999")
    page.press("#closure-target", "Enter")
    pop.wait_for(state="visible")
    pop.locator('[data-act="close"]').click()
    page.wait_for_selector("#toast.toast--err:not([hidden])")
    assert "Close node 999" in page.inner_text("#toast")
    assert all("status of 4" in e for e in console.errors), console.errors
    ctx.close()
    ctx2.close()


def test_page_shows_a_pending_closure_until_it_is_active(server: str, browser: Any) -> None:
    """By keyboard alone (the Closures panel's field, then the form): a node that A's
    released route still has to pass is closed pending, drawn so and listed as waiting for
    A; once A reports that it has passed, the closure is active (`closure.active`)."""
    base = f"{server}/v1/maps/hall-pending"
    httpx.post(f"{server}/v1/maps", json={"id": "hall-pending", "grid": {"rows": 8, "cols": 8},
                                          "execution": "confirmed"}).raise_for_status()
    httpx.post(f"{base}/routes", json={"agv_id": "A", "start": 1, "goal": 8, "start_time": 0}
               ).raise_for_status()
    ctx, page, console = open_page(browser, f"{server}/#map=hall-pending")
    wait_ready(page)
    page.focus("#closure-target")
    page.keyboard.type("2")
    page.keyboard.press("Enter")
    page.wait_for_selector("#closure-pop:not([hidden])")
    assert "Close node 2" in page.inner_text("#closure-pop")
    page.keyboard.type("inspection")  # the focus is in the form's first field
    page.keyboard.press("Tab")
    page.keyboard.type("0")
    page.keyboard.press("Enter")
    page.wait_for_selector('#layer-closures g.closure-node.pending[data-node="2"]',
                           state="attached")
    row = page.locator("#closures .closure-row")
    assert "pending" in row.inner_text() and "waits for A at node 2" in row.inner_text()
    # What the toast said (its text stays once it hides after 3 s; the waits above may
    # take longer than that on a busy machine).
    assert "pending" in (page.text_content("#toast") or "")
    assert page.evaluate("document.activeElement.id") == "closure-target"  # focus back
    page.screenshot(path=str(ARTIFACTS / "web-closure-pending.png"))

    httpx.post(f"{base}/agvs/A/progress", json={"node": 3, "time": 2.5}).raise_for_status()
    page.wait_for_selector('#events li[data-type="closure.active"]', state="attached")
    page.wait_for_selector('#layer-closures g.closure-node[data-node="2"]:not(.pending)',
                           state="attached")
    assert "active" in row.inner_text() and "waits for" not in row.inner_text()
    assert console.errors == [], console.errors
    ctx.close()


# -- idle AGVs make way -------------------------------------------------------------------------
def test_page_shows_make_way_routes_and_toggles_movable(server: str, browser: Any) -> None:
    """Issue 21 in the page: on a map whose idle AGVs make way, the header says so and the
    no-parking nodes are marked; P stands idle on the goal of A's route. P's Movable switch,
    worked by the keyboard, reaches the service (PATCH); then A's route, planned through the
    form, moves P out of the way: the answer and the toast say whom it moved, and P's route
    is listed, drawn (dotted, with a tooltip) and logged as "making way for A"."""
    base = f"{server}/v1/maps/hall-way"
    httpx.post(f"{server}/v1/maps", json={"id": "hall-way", "grid": {"rows": 4, "cols": 6},
                                          "idle_agvs": "make_way", "no_parking": [5, 12]}
               ).raise_for_status()
    httpx.put(f"{base}/agvs/P", json={"node": 6, "heading": "W", "since": 0.0}
              ).raise_for_status()
    ctx, page, console = open_page(browser, f"{server}/#map=hall-way")
    wait_ready(page)
    assert "idle AGVs make way" in page.inner_text("#map-meta")
    assert page.locator("#layer-static path.no-parking").count() == 1

    # P's switch: off, as the service says; Tab to it and Enter turns it on there.
    switch = '#routes .agv-row[data-agv="P"] [data-act="movable"]'
    page.wait_for_selector(switch)
    assert page.get_attribute(switch, "aria-pressed") == "false"
    page.focus('#routes .agv-row[data-agv="P"] [data-act="remove"]')
    page.keyboard.press("Shift+Tab")
    assert page.evaluate("document.activeElement.dataset.act") == "movable"
    page.keyboard.press("Enter")
    page.wait_for_selector(f'{switch}[aria-pressed="true"]')
    assert httpx.get(f"{base}/agvs/P").json()["movable"] is True
    assert page.evaluate("document.activeElement.dataset.act") == "movable"  # focus kept

    # A's route to P's node, through the form: P makes way.
    page.fill("#f-agv", "A")
    page.fill("#f-start", "1")
    page.fill("#f-goal", "6")
    page.fill("#f-time", "0")
    page.click("#f-submit")
    page.wait_for_selector(".result--ok", timeout=10_000)
    result = page.inner_text("#form-result")
    assert "Route committed for A" in result, result
    moved = httpx.get(f"{base}/routes/P").json()
    assert moved["reason"] == "make_way" and moved["for_agv"] == "A"
    parked = moved["steps"][-1]["node"]
    assert parked not in (5, 6, 12), moved  # off A's way, not at a no-parking node
    assert f"Moved 1 AGV out of the way: P 6 → {parked}" in result, result
    assert "moved 1 AGV out of the way: P" in (page.text_content("#toast") or "")

    row = page.locator('#routes .agv-row[data-agv="P"]')
    page.wait_for_selector('#routes .agv-row[data-agv="P"] .tag--makeway')
    assert row.locator(".tag--makeway").inner_text() == "making way for A"
    assert row.locator(".tag--idle").count() == 0  # its idle window went with the move
    group = '#layer-routes g.route[data-agv="P"]'
    page.wait_for_selector(f'{group}[data-reason="make_way"] path.route-makeway',
                           state="attached")
    assert "making way for A" in (page.text_content(f"{group} > title") or "")
    assert page.locator('#layer-routes g.route[data-agv="A"] path.route-makeway').count() == 0
    page.wait_for_selector('#events li[data-type="route.committed"] >> text=making way for A',
                           state="attached", timeout=10_000)
    set_time(page, 1.5)
    page.screenshot(path=str(ARTIFACTS / "web-make-way.png"))

    # Parked where it made way, P stays movable; the switch turns it off at the service.
    page.click(switch)
    page.wait_for_selector(f'{switch}[aria-pressed="false"]')
    assert httpx.get(f"{base}/agvs/P").json()["movable"] is False
    assert console.errors == [], console.errors
    ctx.close()

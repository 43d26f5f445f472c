"""The console in a real headless Chromium (Debian's ``chromium``, driven by Playwright):
an analyst's walk through it, roles and organizations, and an accessibility check.

The app runs in a live uvicorn on 127.0.0.1 on each test database. Without the browser
the tests skip, saying why, except when ``BCM_TEST_REQUIRE_BROWSER=1`` (CI installs it).
``BCM_TEST_SCREENSHOT_DIR=docs`` keeps the record page's screenshot there.
"""

from __future__ import annotations

import importlib.util
import io
import os
import shutil
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest

from model.bearing import fault_frequencies, get_bearing
from tests.service.diagnosis_support import BEARING, FS_HZ, RPM, _signal, make_point, post_record

CHROMIUM = Path("/usr/bin/chromium")
REQUIRE_ENV = "BCM_TEST_REQUIRE_BROWSER"
SCREENSHOT_ENV = "BCM_TEST_SCREENSHOT_DIR"
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
AXE = Path(__file__).resolve().parent / "vendor" / "axe.min.js"
SCREENSHOT_MAX_BYTES = 300_000


def _require_browser() -> None:
    missing = []
    if not CHROMIUM.is_file():
        missing.append(f"Debian's chromium at {CHROMIUM} (apt-get install chromium)")
    if importlib.util.find_spec("playwright") is None:
        missing.append("the playwright package (pip install -e '.[dev]')")
    if missing:
        reason = "the browser tests need " + " and ".join(missing)
        if os.environ.get(REQUIRE_ENV) == "1":
            pytest.fail(f"{REQUIRE_ENV}=1 but {reason}")
        pytest.skip(reason)


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    _require_browser()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        chromium = playwright.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        yield chromium
        chromium.close()


class Live:
    """The app serving on 127.0.0.1, with the seeded keys and records."""

    def __init__(self, url: str) -> None:
        self.url = url
        self.keys: dict[str, str] = {}
        self.records: dict[str, dict[str, Any]] = {}


@pytest.fixture(scope="module")
def live(database_url: str, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Live]:
    import uvicorn

    import service.orm.tables  # noqa: F401
    from service.auth.service import create_key
    from service.config import Settings
    from service.db import session_scope
    from service.main import create_app
    from service.orm import Base

    settings = Settings(
        database_url=database_url,
        data_dir=tmp_path_factory.mktemp("console") / "data",
        diagnosis_workers=0,
    )
    app = create_app(settings)
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=0, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not server.started:
        assert time.monotonic() < deadline, "uvicorn did not start"
        time.sleep(0.05)
    port = server.servers[0].sockets[0].getsockname()[1]
    live = Live(f"http://127.0.0.1:{port}")
    with session_scope(app.state.engine) as session:
        for name, org, role in (
            ("write", "acme", "write"),
            ("read", "acme", "read"),
            ("other", "globex", "write"),
        ):
            live.keys[name] = create_key(session, organization=org, role=role).token  # type: ignore[arg-type]
    try:
        with httpx.Client(base_url=live.url, timeout=120) as client:
            auth = {"Authorization": f"Bearer {live.keys['write']}"}
            _, point = make_point(client, auth, name="pump-1")
            live.records["outer"] = post_record(client, auth, "outer", point_id=point)
            _, healthy_point = make_point(client, auth, name="fan-2")
            live.records["healthy"] = post_record(client, auth, "healthy", point_id=healthy_point)
            other = {"Authorization": f"Bearer {live.keys['other']}"}
            live.records["other"] = post_record(client, other, "healthy")
        yield live
    finally:
        server.should_exit = True
        thread.join(timeout=30)
        with app.state.engine.begin() as connection:
            for table in reversed(Base.metadata.sorted_tables):
                connection.execute(table.delete())
        app.state.engine.dispose()


def _page(browser: Any, live: Live, key: str, **context: Any) -> Any:
    """A new page signed in with ``key`` (through the sign-in form), on the fleet page."""
    page = browser.new_context(viewport={"width": 1280, "height": 900}, **context).new_page()
    page.goto(f"{live.url}/ui/")
    assert page.url.endswith("/ui/login")
    page.fill("#api_key", key)
    page.click("button[type=submit]")
    page.wait_for_url(f"{live.url}/ui/")
    return page


def expect(locator: Any) -> Any:
    """Playwright's auto-retrying assertion (imported late: the module loads without it),
    with 30 s to come true, as its actions have: a loaded CI machine answers slowly."""
    from playwright.sync_api import expect as playwright_expect

    playwright_expect.set_options(timeout=30_000)
    return playwright_expect(locator)


def _expected_cursors(speed_hz: float) -> dict[tuple[str, int, int], float]:
    ff = fault_frequencies(get_bearing(BEARING), shaft_speed_hz=speed_hz)
    out: dict[tuple[str, int, int], float] = {}
    for k in range(1, 6):
        out[("shaft", k, 0)] = k * speed_hz
        out[("ftf", k, 0)] = k * ff.ftf_hz
        out[("bpfo", k, 0)] = k * ff.bpfo_hz
        for m in (-1, 0, 1):
            out[("bpfi", k, m)] = k * ff.bpfi_hz + m * speed_hz
            out[("bsf", k, m)] = k * ff.bsf_hz + m * ff.ftf_hz
    return out


def _check_summary(page: Any, diagnosis: dict[str, Any]) -> None:
    """The record page's size, quality and levels rows, as a reader should see them."""
    terms = page.eval_on_selector_all(
        "#summary dt", "dts => dts.map(t => [t.textContent, t.nextElementSibling.textContent])"
    )
    rows = dict(terms)
    interval = diagnosis["size_interval_mm"]
    if diagnosis["size_mm"] is None:
        assert diagnosis["size_below_resolution"]
        assert rows["Size"] == f"below {interval[1]:.2f} mm (not resolved)"
    else:
        assert rows["Size"].startswith(f"{diagnosis['size_mm']:.2f} mm (")
    flags = page.eval_on_selector_all("#summary .flag", "fs => fs.map(f => f.textContent)")
    assert len(flags) == len(set(flags)), flags  # a flag once, however it is known
    assert ("speed unconfirmed" in flags) == (not diagnosis["speed_refined"])
    levels = rows["Levels"]
    assert "RMS " in levels and "m/s²" in levels and "crest factor" in levels
    assert "_" not in levels  # names for a reader, not the JSON keys


def test_an_analyst_signs_in_reads_a_record_uploads_and_signs_out(
    browser: Any, live: Live, tmp_path: Path
) -> None:
    page = _page(browser, live, live.keys["write"])
    rows = page.locator("#fleet tbody tr[data-point]")
    rows.first.wait_for()
    assert rows.count() == 2
    assert "outer race" in rows.nth(0).inner_text()  # worst first
    assert "healthy" in rows.nth(1).inner_text()
    assert "globex" not in page.content()

    rows.nth(0).locator("th a").click()
    page.wait_for_url("**/ui/points/*")
    page.locator("#chart-confidence canvas").wait_for()
    assert page.locator("#title").inner_text() == "pump-1 / DE"
    page.locator("#records tbody tr th a").first.click()

    record = live.records["outer"]
    page.wait_for_url(f"**/ui/records/{record['id']}")
    page.locator("body[data-ready=true]").wait_for()
    summary = page.locator("#summary").inner_text()
    assert "outer race" in summary
    _check_summary(page, record["diagnosis"])
    cursors = page.eval_on_selector_all(
        "#cursors tbody tr",
        """rows => rows.map(r => ({family: r.dataset.family, harmonic: +r.dataset.harmonic,
            sideband: +r.dataset.sideband, hz: +r.dataset.hz,
            text: r.querySelector('.hz').textContent, order: +r.dataset.order}))""",
    )
    speed = record["diagnosis"]["shaft_speed_hz"]
    expected = _expected_cursors(speed)
    assert {(c["family"], c["harmonic"], c["sideband"]) for c in cursors} == set(expected)
    for c in cursors:
        want = expected[(c["family"], c["harmonic"], c["sideband"])]
        assert c["hz"] == pytest.approx(want, rel=1e-9), c
        assert c["text"] == f"{want:.2f}"
        assert c["order"] == pytest.approx(want / speed, rel=1e-9)
    # the envelope chart's first view reaches past 5 x BPFO
    envelope = page.locator("#chart-envelope")
    assert float(envelope.get_attribute("data-hi")) > 5 * expected[("bpfo", 1, 0)]
    # the README's screenshot: the page as it opens
    shot = tmp_path / "console-record.png"
    page.screenshot(
        path=str(shot), full_page=True, clip={"x": 0, "y": 0, "width": 1280, "height": 1700}
    )
    assert 10_000 < shot.stat().st_size < SCREENSHOT_MAX_BYTES
    if os.environ.get(SCREENSHOT_ENV):
        shutil.copy(shot, Path(os.environ[SCREENSHOT_ENV]) / shot.name)

    # zoom with the keyboard: type the range, press Enter
    page.focus("#spectrum-lo")
    page.keyboard.type("50")
    page.keyboard.press("Tab")
    page.keyboard.type("400")
    page.keyboard.press("Enter")
    expect(page.locator("#chart-spectrum")).to_have_attribute("data-hi", "400")
    assert float(page.locator("#chart-spectrum").get_attribute("data-lo")) == 50

    # upload: a file, the bearing found by searching the catalogue, rpm and fs
    samples = np.frombuffer(_signal("outer", 5), dtype="<f4")
    buffer = io.BytesIO()
    np.save(buffer, samples)
    upload_file = tmp_path / "outer.npy"
    upload_file.write_bytes(buffer.getvalue())
    page.click("nav >> text=Upload")
    page.wait_for_url("**/ui/upload")
    page.set_input_files("#file", str(upload_file))
    page.fill("#bearing", "6205")
    expect(page.locator(f"#bearing-list option[value='{BEARING}']")).to_have_count(1)
    page.fill("#bearing", BEARING)
    page.fill("#rpm", str(RPM))
    page.fill("#fs_hz", str(FS_HZ))
    page.click("#submit")
    page.locator("#result").wait_for(state="visible", timeout=120_000)
    assert page.locator("#result-verdict").inner_text() == "outer race"
    page.click("#result-link")
    page.locator("body[data-ready=true]").wait_for()

    page.click("text=Sign out")
    page.wait_for_url("**/ui/login?signed_out=1")
    page.goto(f"{live.url}/ui/")
    assert page.url.endswith("/ui/login")


def test_a_read_key_cannot_rerun_a_diagnosis(browser: Any, live: Live) -> None:
    page = _page(browser, live, live.keys["read"])
    record = live.records["outer"]
    page.goto(f"{live.url}/ui/records/{record['id']}")
    page.locator("body[data-ready=true]").wait_for()
    assert page.locator("#rerun").is_disabled()
    assert "read-only" in page.locator("#rerun-note").inner_text()
    # and the server refuses it even when the page is bypassed
    status = page.evaluate(
        """async (id) => {
            const s = await (await fetch('/ui/api/session')).json();
            const r = await fetch(`/ui/api/records/${id}/diagnoses`,
                {method: 'POST', headers: {'X-CSRF-Token': s.csrf_token}});
            return r.status;
        }""",
        record["id"],
    )
    assert status == 403


def test_another_organizations_record_is_not_found(browser: Any, live: Live) -> None:
    page = _page(browser, live, live.keys["write"])
    page.goto(f"{live.url}/ui/records/{live.records['other']['id']}")
    expect(page.locator("#title")).to_have_text("Record not found")
    assert "no record" in page.locator("#status").inner_text()


def _axe_violations(page: Any) -> list[dict[str, Any]]:
    page.add_script_tag(path=str(AXE))
    result = page.evaluate(
        "async () => await axe.run(document, {runOnly: ['wcag2a', 'wcag2aa', 'wcag21aa']})"
    )
    return [
        {"id": v["id"], "nodes": [n["target"] for n in v["nodes"]]} for v in result["violations"]
    ]


def test_every_page_passes_axe_and_works_from_the_keyboard(browser: Any, live: Live) -> None:
    # axe-core is injected as a script: the console's CSP would (rightly) refuse it
    page = _page(browser, live, live.keys["write"], bypass_csp=True)
    record, point = live.records["outer"], live.records["outer"]["point_id"]
    for path, ready in (
        ("/ui/", "#fleet tbody tr[data-point]"),
        (f"/ui/points/{point}", "#records tbody tr"),
        (f"/ui/records/{record['id']}", "body[data-ready=true]"),
        ("/ui/upload", "#point option >> nth=1"),
    ):
        page.goto(f"{live.url}{path}")
        page.locator(ready).first.wait_for(state="attached")
        assert _axe_violations(page) == [], path
    # keyboard: the skip link first, then the navigation; Enter follows a link
    page.goto(f"{live.url}/ui/")
    page.locator("#fleet tbody tr[data-point]").first.wait_for()
    page.keyboard.press("Tab")
    assert page.evaluate("document.activeElement.textContent") == "Skip to content"
    page.keyboard.press("Tab")
    page.keyboard.press("Tab")
    assert page.evaluate("document.activeElement.textContent") == "Fleet"
    page.keyboard.press("Tab")
    assert page.evaluate("document.activeElement.textContent") == "Upload"
    page.keyboard.press("Enter")
    page.wait_for_url("**/ui/upload")
    login = browser.new_context(bypass_csp=True).new_page()
    login.goto(f"{live.url}/ui/login")
    assert _axe_violations(login) == []
    assert login.evaluate("document.activeElement.id") == "api_key"


def test_without_chromium_the_browser_tests_skip_saying_why(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import sys

    monkeypatch.setattr(sys.modules[__name__], "CHROMIUM", tmp_path / "no-chromium")
    monkeypatch.delenv(REQUIRE_ENV, raising=False)
    with pytest.raises(pytest.skip.Exception, match="apt-get install chromium"):
        _require_browser()
    monkeypatch.setenv(REQUIRE_ENV, "1")
    with pytest.raises(pytest.fail.Exception, match="BCM_TEST_REQUIRE_BROWSER=1 but"):
        _require_browser()

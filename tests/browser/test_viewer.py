"""The viser 3D viewer of a run renders in headless Chromium (issue 7): a non-blank canvas
in which the wheelsets and the contact patches are present (the picture changes where
they are hidden), and flange-gap labels and the page's gap table show numbers."""

from __future__ import annotations

import re
import time

import numpy as np
import pytest

from tests.browser.conftest import missing_browser

pytest.importorskip("viser")
_why = missing_browser()
if _why:
    pytest.skip(_why, allow_module_level=True)

from playwright.sync_api import expect  # noqa: E402

#: Close-up of the leading wheelset's right wheel (viser frame: x forward, y left, z up).
CAMERA = "?initialCameraPosition=0.9,-1.5,0.35&initialCameraLookAt=0,-0.7,0.0"


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    """A 3 m quickstart run (about 0.07 s simulated) saved with its scenario."""
    from solver.run import simulate
    from solver.scenario import load_scenario
    from tests.api.conftest import REPO

    scn = load_scenario(REPO / "examples" / "scenarios" / "quickstart.toml")
    scn = scn.model_copy(update={"run": scn.run.model_copy(update={"distance": 3.0}),
                                 "solver": scn.solver.model_copy(update={"window_sleepers": 60})})
    out = tmp_path_factory.mktemp("viewer-run")
    simulate(scn).save(out, scenario=scn.model_dump(mode="json"))
    return out


@pytest.fixture
def viewer(short_run):
    from server.viewer.cli import start_viewer, stop_viewer

    server = start_viewer(short_run, exaggeration=20.0)
    yield server
    stop_viewer(server)


def _pixels(page, path):
    from PIL import Image

    # A page screenshot clipped to the canvas: an element screenshot would wait for the
    # element to be "stable" over animation frames, which software WebGL makes slow.
    page.screenshot(path=str(path), clip=page.locator("canvas").first.bounding_box(), timeout=90_000)
    return np.asarray(Image.open(path).convert("RGB"), dtype=np.int16)


def _changed(a, b):
    return int((np.abs(a - b).max(axis=2) > 40).sum())


def _settled(page, path, timeout_s=60.0):
    """The canvas once two screenshots in a row are the same (the scene has arrived and
    been drawn), or the last one after ``timeout_s``."""
    shot = _pixels(page, path)
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        again = _pixels(page, path)
        if _changed(shot, again) == 0:
            return again
        shot = again
    return shot


def _until_changed(page, path, reference, least, timeout_s=60.0):
    """The canvas once more than ``least`` pixels differ from ``reference`` (a change sent
    to the browser over viser's WebSocket is drawn some frames later; a screenshot taken
    at once could still show the old scene), or the last one after ``timeout_s``."""
    t_end = time.monotonic() + timeout_s
    while True:
        shot = _pixels(page, path)
        if _changed(reference, shot) > least or time.monotonic() > t_end:
            return shot


def test_viewer_renders_wheelset_patches_and_gaps(viewer, page, artifacts):
    scene = viewer.run_scene
    scene.show(scene.t.size // 2)
    for key, label in scene.labels.items():
        assert re.fullmatch(r"ws\d (left|right): gap \d+\.\d mm", label.text), label.text
        assert scene.gaps[key] == pytest.approx(float(label.text.split()[-2]) * 1e-3, abs=6e-5)
    assert all(p.visible for p in scene.patch.values()), "every wheel is on its rail: 8 patches"

    page.set_viewport_size({"width": 1000, "height": 700})  # software WebGL: fewer pixels
    page.goto(f"http://127.0.0.1:{viewer.get_port()}/{CAMERA}")
    expect(page.get_by_text("Flange gap now")).to_be_visible(timeout=60_000)
    close = page.locator(".mantine-Notification-closeButton")
    if close.count():  # the "software WebGL" notice would cover part of the canvas
        # A dispatched click: a real one waits for "scheduled navigations", which a page busy
        # with software WebGL on a loaded 2-core machine may not report within 30 s.
        close.first.dispatch_event("click")
    # The gap table of the page shows every wheel's gap in millimetres.
    table = page.locator("table").filter(has_text="left gap").first
    assert len(re.findall(r"\d+\.\d mm", table.inner_text())) == 8, table.inner_text()
    assert "exaggeration" in page.inner_text("body")

    full = _settled(page, artifacts / "viewer.png")
    small = full[::8, ::8].reshape(-1, 3)
    assert len({tuple(p) for p in small}) > 50, "the canvas is (nearly) one colour"

    scene.show_patches.value = False
    no_patch = _until_changed(page, artifacts / "viewer-no-patches.png", full, 30)
    scene.show_patches.value = True
    scene.show_wheelsets.value = False
    no_ws = _until_changed(page, artifacts / "viewer-no-wheelsets.png", full, 5000)
    scene.show_wheelsets.value = True
    assert _changed(full, no_patch) > 30, "no contact patch in the picture"
    assert _changed(full, no_ws) > 5000, "no wheelset in the picture"
    assert not page.console_errors, page.console_errors


def test_finished_job_opens_its_3d_view_through_the_service(web_server, page, artifacts):
    """The web page's finished-job view links to /viz/jobs/<id>/ on the service's port; the
    viser page loads through the gateway's relay (HTTP, then its WebSocket with the cookie)."""
    from tests.browser.test_page import open_page

    r = web_server.client.post("/api/jobs", json={"preset": "quickstart", "overrides": {"run": {"distance": 3.0}}})
    assert r.status_code == 201, r.text
    job_id = r.json()["id"]
    assert web_server.wait_for(job_id)["status"] == "succeeded"

    page.set_viewport_size({"width": 1000, "height": 700})
    open_page(page, web_server)
    page.locator(f"[data-testid=job-row][data-job-id='{job_id}']").click()
    expect(page.locator("#detail-status")).to_have_text("succeeded", timeout=30_000)
    link = page.locator("[data-testid=open-3d]")
    expect(link).to_be_visible()
    href = link.get_attribute("href")
    assert href.startswith(f"/viz/jobs/{job_id}/?token=")
    page.goto(web_server.url + href)
    expect(page.get_by_text("Flange gap now")).to_be_visible(timeout=90_000)  # GUI came over the relayed socket
    assert len(re.findall(r"\d+\.\d mm", page.locator("table").filter(has_text="left gap").first.inner_text())) == 8
    page.screenshot(path=str(artifacts / "viewer-through-service.png"), timeout=90_000)

"""`meojax studio`: its JSON API over a real server, and its page in a real browser (headless
Chromium from Debian's packages, driven by selenium; those tests skip with the reason without it).

The session edits with the spline infill: these tests are about the page and the server, and the
diffusion engine has its own tests.
"""

from __future__ import annotations

import io
import json
import shutil
import threading
import time
import urllib.error
import urllib.request

import numpy as np
import pytest
from _shared import need_data

import meojax as mj
from meojax.session import Session
from meojax.studio.server import Studio, bind, serve, url

CONTEXT = "A person does a side kick with the right leg."


@pytest.fixture(scope="module")
def server():
    need_data("deepmimic")
    studio = Studio(Session(mj.load("deepmimic:kick"), context=CONTEXT, infill="spline"))
    sock = bind("127.0.0.1", 0)
    thread = threading.Thread(target=serve, args=(studio, sock), daemon=True)
    thread.start()
    base = url(sock)
    for _ in range(100):
        try:
            urllib.request.urlopen(base + "api/session", timeout=1)
            break
        except OSError:
            time.sleep(0.1)
    yield base, studio


def request(base, path, body=None, *, headers=None, raw: bytes | None = None, method=None):
    data = raw if raw is not None else (json.dumps(body).encode() if body is not None else None)
    h = {"Content-Type": "application/json"} if body is not None else {}
    h.update(headers or {})
    req = urllib.request.Request(base + path, data=data, headers=h, method=method or ("POST" if data is not None else "GET"))
    try:
        with urllib.request.urlopen(req, timeout=120) as response:
            return response.status, response.read()
    except urllib.error.HTTPError as error:
        return error.code, error.read()


def wait_for_job(base, timeout=300) -> dict:
    deadline = time.time() + timeout
    while time.time() < deadline:
        job = json.loads(request(base, "api/job")[1])
        if job["state"] != "running":
            return job
        time.sleep(0.2)
    raise AssertionError("the step did not finish")


# The API ---------------------------------------------------------------------------------------


def test_the_api_runs_a_step_and_the_stack_shows_how_it_was_made(server):
    base, studio = server
    after = f"motion_{len(studio.session)}"
    status, body = request(base, "api/run", {"program": "load motion_0\nlet kick = when right_ankle highest\n"
                                                      f"translate right_ankle up by 10cm at kick\nsave {after}\n"})
    assert status == 202
    job = wait_for_job(base)
    assert job["state"] == "done", job
    stack = json.loads(request(base, "api/session")[1])["stack"]
    made = next(e for e in stack if e["name"] == job["result"]["saved"])
    assert made["parent"] == "motion_0" and "translate right_ankle" in made["program"]
    from meojax.constraints import compile_program, resolve

    kick = resolve(compile_program(mj.parse(made["program"])), studio.session["motion_0"]).moments["kick"].frame
    assert made["keyframes"] == [kick] and made["moments"][0] == {
        "name": "kick", "frame": kick, "why": made["moments"][0]["why"]}
    assert made["windows"][0][0] < kick < made["windows"][0][1]


def test_the_page_has_an_icon_and_favicon_ico_is_served(server):
    base, _ = server
    with urllib.request.urlopen(base + "favicon.ico", timeout=30) as response:  # no 404 in the page's log
        assert response.status == 200 and response.headers["Content-Type"] == "image/svg+xml"
        icon = response.read()
    assert icon.lstrip().startswith(b"<svg") and len(icon) < 4096
    assert request(base, "static/favicon.svg") == (200, icon)
    assert '<link rel="icon" href="/static/favicon.svg" type="image/svg+xml">' in request(base, "")[1].decode()


def test_a_failed_step_says_its_error_and_changes_nothing(server):
    base, studio = server
    before = studio.session.names
    request(base, "api/run", {"program": "load motion_0\nrotate left_knee flex at frame 4000\nsave motion_9\n"})
    job = wait_for_job(base)
    assert job["state"] == "failed" and "line 3" in job["error"] and studio.session.names == before


def test_explain_gives_every_problem_with_its_line_and_column(server):
    base, _ = server
    answer = json.loads(request(base, "api/explain", {"program": "load motion_0\nlet a = frame 3\nlet a = frame 4\nsave motion_7"})[1])
    assert [(e["line"], e["column"]) for e in answer["errors"]] == [(3, 1), (4, 1), (4, 1)]  # the save's name, no edit
    answer = json.loads(request(base, "api/explain", {"program": "load motion_0\nrotate right_knee flex at middle\nsave motion_2"})[1])
    assert "Motion: 47 frames" in answer["explain"]


def test_motions_are_named_by_the_session_never_by_a_path(server):
    base, _ = server
    for path in ("api/motion/..%2F..%2Fetc%2Fpasswd", "api/motion/motion_99", "api/motion/session.json/download"):
        assert request(base, path)[0] in (400, 404), path
    assert request(base, "api/motion/motion_0/download?format=exe")[0] == 400


def test_requests_another_site_could_send_are_refused(server):
    base, _ = server
    assert request(base, "api/say", raw=b"text=kick", headers={"Content-Type": "text/plain"})[0] == 400
    assert request(base, "api/upload?filename=a.bvh", raw=b"x")[0] == 400  # no X-Meojax header
    assert request(base, "api/session", headers={"Host": "attacker.example"})[0] == 400


def test_a_bad_upload_gets_the_loaders_message_and_keeps_the_session(server, tmp_path):
    base, studio = server
    before = studio.session
    status, body = request(base, "api/upload?filename=broken.bvh", raw=b"HIERARCHY\nROOT x\n{", headers={"X-Meojax": "1"})
    assert status == 400 and json.loads(body)["error"].startswith("broken.bvh: ") and studio.session is before


def test_a_download_is_the_file_mj_save_writes(server, tmp_path):
    base, studio = server
    for fmt in ("bvh", "npz"):
        status, body = request(base, f"api/motion/motion_0/download?format={fmt}")
        mj.save(studio.session["motion_0"], tmp_path / f"m.{fmt}")
        saved = (tmp_path / f"m.{fmt}").read_bytes()
        if fmt == "bvh":
            assert status == 200 and body == saved
        else:  # a zip's timestamps differ; its arrays do not
            a, b = np.load(io.BytesIO(body)), np.load(io.BytesIO(saved))
            assert status == 200 and all(np.array_equal(a[k], b[k]) for k in b.files)


# The page, in a browser ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def browser(server):
    webdriver = pytest.importorskip("selenium.webdriver", reason="needs selenium (pip install -e '.[test]')")
    chromium, driver = shutil.which("chromium"), shutil.which("chromedriver")
    if not (chromium and driver):
        pytest.skip("needs Debian's chromium and chromium-driver (apt-get install chromium chromium-driver)")
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for flag in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--window-size=1400,900",
                 "--use-angle=swiftshader", "--enable-unsafe-swiftshader"):
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    b = webdriver.Chrome(service=Service(driver), options=options)
    b.get(server[0])
    wait(b, "return window.studio && window.studio.ready && window.studio.drawn > 2")
    yield b
    b.quit()


def wait(b, script: str, timeout: float = 120):
    deadline = time.time() + timeout
    while time.time() < deadline:
        value = b.execute_script(script)
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for: {script}")


def canvas_pixels(b) -> np.ndarray:
    from PIL import Image

    png = b.find_element("id", "canvas").screenshot_as_png
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)


def coloured(pixels: np.ndarray, rgb) -> int:
    """Pixels within 60 of a colour, per channel: the figure's, shaded by the lights."""
    return int((np.abs(pixels - np.array(rgb)).max(-1) < 60).sum())


BLUE, RED, GHOST = (0x1e, 0x88, 0xe5), (0xe5, 0x39, 0x35), (0x8e, 0x24, 0xaa)


def pause_at(b, frame: int) -> None:
    b.execute_script("const s = document.getElementById('scrub'); s.value = arguments[0];"
                     "s.dispatchEvent(new Event('input'));", frame)
    wait(b, f"return window.studio.frame === {frame} && !window.studio.playing")
    time.sleep(0.3)  # a few frames drawn


def test_the_page_loads_without_an_error_in_the_console(browser):
    """Nothing the page asks for is missing (a favicon.ico that was not there logged a 404)."""
    browser.refresh()
    wait(browser, "return window.studio && window.studio.ready && window.studio.drawn > 2")
    time.sleep(0.5)  # the icon is fetched after the page has loaded
    errors = [entry["message"] for entry in browser.get_log("browser") if entry["level"] == "SEVERE"]
    assert not errors, errors


def test_the_canvas_draws_a_figure_with_left_and_right_colours(browser):
    pause_at(browser, 0)
    pixels = canvas_pixels(browser)
    assert coloured(pixels, BLUE) > 200 and coloured(pixels, RED) > 200


def test_scrubbing_changes_the_pose(browser):
    pause_at(browser, 0)
    first = canvas_pixels(browser)
    pause_at(browser, 25)
    assert browser.find_element("id", "frame").text.startswith("25 /")
    assert (np.abs(canvas_pixels(browser) - first).max(-1) > 40).sum() > 300


def test_an_instruction_typed_in_the_chat_joins_the_stack_and_plays(browser):
    names = browser.execute_script("return window.studio.session.names")
    browser.find_element("id", "say").send_keys("Can you get that kick higher?\n")
    new = f"motion_{len(names)}"
    wait(browser, f"return window.studio.viewed === '{new}' && !window.studio.busy", timeout=300)
    item = browser.find_element("css selector", f"#stack li[data-name='{new}']")
    assert "kick higher" in item.text and "from motion_" in item.text
    assert browser.find_elements("css selector", "#timeline .key") and browser.find_elements("css selector", "#timeline .window")
    assert "playing" in browser.find_element("id", "status").text


def test_comparing_draws_the_second_motion_as_a_ghost_and_beside(browser):
    pause_at(browser, 20)
    assert coloured(canvas_pixels(browser), GHOST) < 50
    browser.find_element("css selector", "#stack li[data-name='motion_0'] .compare").click()
    wait(browser, "return window.studio.compared === 'motion_0'")
    pause_at(browser, 20)
    assert coloured(canvas_pixels(browser), GHOST) > 100
    browser.execute_script("const m = document.getElementById('compare-mode'); m.value = 'beside';"
                           "m.dispatchEvent(new Event('change'));")
    pause_at(browser, 20)
    assert coloured(canvas_pixels(browser), GHOST) > 100 and "beside" in browser.find_element("id", "ghost-label").text
    browser.find_element("id", "stop-compare").click()
    wait(browser, "return window.studio.compared === null")


def test_a_broken_program_is_underlined_at_its_line_and_column(browser):
    editor = browser.find_element("id", "program")
    editor.clear()
    editor.send_keys("load motion_0\nrotate lft_knee flex at middle\nsave motion_9")
    mark = wait(browser, "return document.querySelector('#underlay mark[data-line]')")
    assert (mark.get_attribute("data-line"), mark.get_attribute("data-column")) == ("2", "8") and mark.text == "lft_knee"
    problems = browser.find_element("id", "problems").text
    assert "line 2, column 8: unknown joint 'lft_knee' (did you mean left_knee?)" in problems


def test_the_download_link_gives_the_bvh_that_mj_save_writes(browser, server, tmp_path):
    base, studio = server
    link = browser.find_element("css selector", "#stack li[data-name='motion_0'] .downloads a")
    assert link.get_attribute("href") == base + "api/motion/motion_0/download?format=bvh"
    text = browser.execute_async_script("fetch(arguments[0]).then(r => r.text()).then(arguments[1])", link.get_attribute("href"))
    mj.save(studio.session["motion_0"], tmp_path / "m.bvh")
    assert text == (tmp_path / "m.bvh").read_text()

"""The studio's screenshots and its time from a typed instruction to the new motion playing.

    python experiments/studio_screenshots.py [--out docs/images] [--infill diffusion]

Starts `meojax studio` on deepmimic:kick in this process, drives the page in headless Chromium
(selenium, Debian's chromium and chromium-driver), types the paper's Figure 1 conversation, and
writes studio-kick.png (the session after three edits), studio-compare.png (motion_3 against
motion_0 as a ghost) and studio-error.png (a broken program); prints one JSON row per instruction:
the seconds from pressing Enter to the new motion playing, as the page measures them. With
--cache DIR it keeps compiled kernels there as `meojax studio` does: the first run compiles them,
a second run loads them.
"""

from __future__ import annotations

import argparse
import json
import shutil
import threading
import time
from pathlib import Path

from selenium import webdriver
from selenium.webdriver.chrome.service import Service

import meojax as mj
from meojax.session import Session
from meojax.studio.server import Studio, bind, serve, url

ROOT = Path(__file__).resolve().parents[1]
CONTEXT = "A person does a side kick with the right leg."
SAID = ("Can you get that kick higher?", "Kick faster!", "After you kick, guard your face with your hands.")


def wait(b, script, timeout=600):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if value := b.execute_script(script):
            return value
        time.sleep(0.1)
    raise TimeoutError(script)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "images")
    ap.add_argument("--infill", default="diffusion")
    ap.add_argument("--cache", type=Path, help="keep compiled kernels here, as `meojax studio` does in ~/.cache/meojax")
    args = ap.parse_args()
    if args.cache:
        from meojax import kernels

        kernels.enable(args.cache)
    args.out.mkdir(parents=True, exist_ok=True)
    studio = Studio(Session(mj.load("deepmimic:kick"), context=CONTEXT, infill=args.infill))
    sock = bind()
    threading.Thread(target=serve, args=(studio, sock), daemon=True).start()
    options = webdriver.ChromeOptions()
    options.binary_location = shutil.which("chromium")
    for flag in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--window-size=1500,860",
                 "--use-angle=swiftshader", "--enable-unsafe-swiftshader"):
        options.add_argument(flag)
    b = webdriver.Chrome(service=Service(shutil.which("chromedriver")), options=options)
    try:
        time.sleep(1)
        b.get(url(sock))
        wait(b, "return window.studio && window.studio.ready")
        for k, text in enumerate(SAID, 1):
            b.find_element("id", "say").send_keys(text + "\n")
            wait(b, f"return window.studio.viewed === 'motion_{k}' && !window.studio.busy")
            seconds = b.execute_script("return window.studio.lastStepSeconds")
            print(json.dumps({"instruction": text, "motion": f"motion_{k}", "infill": args.infill,
                              "seconds_to_playing": round(seconds, 2), "kernel_store": str(args.cache)}))
        b.execute_script("const s = document.getElementById('scrub'); s.value = 20; s.dispatchEvent(new Event('input'));")
        time.sleep(0.5)
        b.save_screenshot(str(args.out / "studio-kick.png"))
        b.find_element("css selector", "#stack li[data-name='motion_0'] .compare").click()
        time.sleep(0.5)
        b.save_screenshot(str(args.out / "studio-compare.png"))
        b.find_element("id", "stop-compare").click()
        editor = b.find_element("id", "program")
        editor.clear()
        editor.send_keys("load motion_3\nlet kick = when right_ankle highest\nrotate lft_elbow flex at kick\n"
                         "translate right_wrist upp at kick + 3\nsave motion_4")
        wait(b, "return document.querySelector('#underlay mark[data-line]')")
        time.sleep(0.3)
        b.save_screenshot(str(args.out / "studio-error.png"))
    finally:
        b.quit()


if __name__ == "__main__":
    main()

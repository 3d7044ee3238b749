#!/usr/bin/env python3
"""Drives the review page of `aigd review` in Debian's headless Chromium, as an annotator would.

The keys and clicks come from PLAN_JSON; what the page showed and the files it downloaded are
printed as one JSON object, which tests/review.rs checks against what aigd itself says. This
script only acts and observes: it fails on a driver error or a time-out, never on a value.

usage: review_page.py INDEX_HTML WORK_DIR PLAN_JSON

PLAN_JSON: {"turns": [{"turn_id", "direction"}...] in page order, "annotator", and either
            "scenario": "keyboard", "change_every": N (every turn with keys alone, every Nth
            set to LEFT|RIGHT), or for the full run: "note", "extra_rows" (text appended to the
            first download before it is loaded back), "screenshot" (the page with a sheet
            enlarged), "page_screenshot" (the page before the download)

Selenium talks to /usr/bin/chromedriver (Debian's chromium-driver) and starts /usr/bin/chromium
with the flags of the review page's screenshot test; Selenium Manager is never asked for a
driver or a browser, so nothing is downloaded. The network is blocked in the browser, and every
request the page makes is read from the performance log.
"""
import json
import os
import sys
import tempfile
import time

from selenium import webdriver
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.action_chains import ActionChains
from selenium.webdriver.common.by import By
from selenium.webdriver.common.keys import Keys
from selenium.webdriver.common import selenium_manager

# The flags of review_page_renders_in_headless_chromium in tests/review.rs.
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--window-size=1000,1400",
]
LOCAL = ("file:", "data:", "blob:")


def no_manager(*_args, **_kwargs):
    raise RuntimeError("Selenium Manager was asked for a driver; give Service a path")


selenium_manager.SeleniumManager.binary_paths = no_manager


def start(profile, downloads):
    o = webdriver.ChromeOptions()
    o.binary_location = "/usr/bin/chromium"
    for f in FLAGS + ["--user-data-dir=" + profile]:
        o.add_argument(f)
    o.add_experimental_option(
        "prefs",
        {"download.default_directory": downloads, "download.prompt_for_download": False},
    )
    o.set_capability("goog:loggingPrefs", {"performance": "ALL", "browser": "ALL"})
    d = webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=o)
    d.execute_cdp_cmd("Network.enable", {})
    d.execute_cdp_cmd(
        "Network.setBlockedURLs", {"urls": ["http://*", "https://*", "ws://*", "wss://*", "ftp://*"]}
    )
    return d


def wait(what, cond, timeout=15.0):
    end = time.time() + timeout
    while True:
        v = cond()
        if v:
            return v
        if time.time() > end:
            raise TimeoutError("timed out waiting for " + what)
        time.sleep(0.05)


SNAPSHOT = """
return {
  progress: document.getElementById('progress').textContent,
  refused: document.getElementById('refused').textContent,
  message: document.getElementById('message').textContent,
  annotator: document.getElementById('annotator').value,
  mode: document.querySelector('input[name=mode]:checked').value,
  download: document.getElementById('download').textContent,
  help_open: document.getElementById('help').open,
  turns: Array.from(document.querySelectorAll('section.turn')).map(s => ({
    turn_id: s.id,
    pressed: Array.from(s.querySelectorAll('.tog')).map(b => b.getAttribute('aria-pressed') === 'true'),
    reviewed: s.classList.contains('reviewed'),
    changed: s.classList.contains('changed'),
    refused: s.classList.contains('refused'),
    current: s.classList.contains('current'),
    badge: s.querySelector('.badge').textContent,
    note: s.querySelector('.note').value,
    status: s.querySelector('.status').textContent,
    covers: s.querySelector('.covers').textContent,
  })),
};
"""


def snapshot(d):
    return d.execute_script(SNAPSHOT)


def keys(d, *ks):
    for k in ks:
        ActionChains(d).send_keys(k).perform()


def other_key(direction):
    """The key that adds the other turn direction: LEFT|RIGHT from either."""
    return {"LEFT": "2", "RIGHT": "1"}[direction]


def own_key(direction):
    return {"LEFT": "1", "RIGHT": "2"}[direction]


def fetch_download(downloads, keep_as):
    path = os.path.join(downloads, "relabels.csv")
    wait("relabels.csv to download", lambda: os.path.isfile(path))
    # Chromium renames the finished file into place, so once it is there it is whole.
    with open(path, "rb") as f:
        data = f.read()
    os.replace(path, os.path.join(downloads, keep_as))
    return data.decode("utf-8")


def requests(d):
    """URLs the page asked for since the last call, other than file:, data: and blob:."""
    out = []
    for e in d.get_log("performance"):
        m = json.loads(e["message"])["message"]
        if m["method"] == "Network.requestWillBeSent":
            url = m["params"]["request"]["url"]
        elif m["method"] == "Network.webSocketCreated":
            url = m["params"]["url"]
        else:
            continue
        if not url.startswith(LOCAL):
            out.append(url)
    return out


def ready(d):
    wait("the page's script", lambda: d.execute_script(
        "return document.getElementById('download').textContent.indexOf('row') > 0"))


def open_page(d, page):
    d.get("about:blank")
    requests(d)  # drop the start page's own requests
    d.get("file://" + os.path.abspath(page))
    ready(d)


def reload(d):
    d.refresh()
    ready(d)


def keyboard_only(d, page, downloads, plan):
    """Every turn with keys alone: Tab to the name, then per turn an optional toggle and Enter,
    then d to download."""
    out = {}
    open_page(d, page)
    keys(d, Keys.TAB)
    out["name_focused"] = d.switch_to.active_element.get_attribute("id") == "annotator"
    keys(d, plan["annotator"], Keys.ENTER)
    for i, t in enumerate(plan["turns"]):
        if i % plan["change_every"] == 0:
            keys(d, other_key(t["direction"]))
        keys(d, Keys.ENTER)
    out["done"] = snapshot(d)
    keys(d, "d")
    out["csv"] = fetch_download(downloads, "keyboard.csv")
    out["requests"] = requests(d)
    out["console_errors"] = [
        e["message"] for e in d.get_log("browser") if e.get("level") == "SEVERE"
    ]
    return out


def annotate(d, page, downloads, root, plan):
    """Two turns set to LEFT|RIGHT, a refused row, both downloads, reload, one sheet enlarged,
    and a second annotator loading the file."""
    turns = plan["turns"]
    a, b, c = turns[0], turns[2], turns[3]
    out = {}
    open_page(d, page)
    out["initial"] = snapshot(d)

    # The annotator's name, typed with keys that would act outside the field.
    name = d.find_element(By.ID, "annotator")
    name.click()
    name.send_keys(plan["annotator"])
    name.send_keys(Keys.ESCAPE)
    out["after_name"] = snapshot(d)

    # Turn 1: add the other direction, confirm (moves on to turn 2).
    keys(d, other_key(a["direction"]), Keys.ENTER)
    # Turn 2 is passed over; turn 3: add the other direction and a note, then confirm.
    keys(d, "j", other_key(b["direction"]), "n")
    active = d.switch_to.active_element
    out["note_field_focused"] = active.get_attribute("class") == "note"
    active.send_keys(plan["note"])
    active.send_keys(Keys.ENTER)
    keys(d, Keys.ENTER)
    # Turn 4: drop its own direction for the other one, a row aigd relabel refuses.
    keys(d, own_key(c["direction"]), other_key(c["direction"]))
    out["refused"] = snapshot(d)
    d.find_element(By.ID, "download").click()
    wait("the refusals dialog", lambda: d.execute_script(
        "return document.getElementById('refusals').open"))
    out["refusal_dialog"] = d.find_element(By.ID, "refusals").text
    out["refusal_with_shown"] = d.find_element(By.ID, "download-with").is_displayed()
    d.find_element(By.ID, "download-cancel").click()
    # Set it back to its own direction: reviewed, not changed. Then back to turn 2.
    keys(d, own_key(c["direction"]), other_key(c["direction"]), "k", "k")
    keys(d, "?")
    out["help_open"] = d.execute_script("return document.getElementById('help').open")
    keys(d, Keys.ESCAPE)
    out["before_download"] = snapshot(d)
    if plan.get("page_screenshot"):
        d.save_screenshot(plan["page_screenshot"])
    d.find_element(By.ID, "download").click()
    out["changed_csv"] = fetch_download(downloads, "changed.csv")
    d.find_element(By.CSS_SELECTOR, "input[name=mode][value=all]").click()
    d.find_element(By.ID, "download").click()
    out["all_csv"] = fetch_download(downloads, "all.csv")

    # A reload keeps everything.
    reload(d)
    out["after_reload"] = snapshot(d)

    # One sheet enlarged.
    d.set_window_size(1400, 1000)
    sheet = d.find_element(By.CSS_SELECTOR, "section.turn .sheet")
    d.execute_script("arguments[0].scrollIntoView({block: 'center'})", sheet)
    sheet.click()
    wait("the enlarged frames", lambda: d.execute_script(
        "var z = document.getElementById('zoom'); return !z.hidden && "
        "Array.from(z.querySelectorAll('img')).every(i => i.complete && i.naturalWidth > 0)"))
    out["zoom"] = d.execute_script("""
        var z = document.getElementById('zoom');
        var figs = Array.from(z.querySelectorAll('.zf'));
        var r = figs[0].querySelector('.zpic').getBoundingClientRect();
        var onset = z.querySelector('.zf.onset').getBoundingClientRect();
        return {
          turn_id: z.getAttribute('data-turn'),
          frames: figs.map(f => +f.dataset.frame),
          onset: figs.filter(f => f.classList.contains('onset')).map(f => +f.dataset.frame),
          covered: figs.filter(f => f.classList.contains('covered')).map(f => +f.dataset.frame),
          captions: figs.map(f => f.querySelector('figcaption').textContent),
          picture_px: [r.width, r.height],
          onset_in_view: onset.top >= 0 && onset.bottom <= window.innerHeight,
        };""")
    time.sleep(0.2)
    d.save_screenshot(plan["screenshot"])
    keys(d, Keys.ESCAPE)
    out["zoom_closed"] = d.execute_script("return document.getElementById('zoom').hidden")
    d.set_window_size(1000, 1400)

    # A second annotator: a fresh browser state, then the first file loaded with two rows
    # the page cannot show.
    d.execute_script("localStorage.clear()")
    reload(d)
    out["cleared"] = snapshot(d)
    imported = os.path.join(root, "to-load.csv")
    with open(imported, "w", newline="") as f:
        f.write(out["changed_csv"] + plan["extra_rows"])
    d.find_element(By.ID, "load").send_keys(imported)
    wait("the file to load", lambda: "Loaded" in d.find_element(By.ID, "message").text)
    out["after_import"] = snapshot(d)
    d.find_element(By.ID, "download").click()
    out["reexport_csv"] = fetch_download(downloads, "reexport.csv")
    out["after_reexport"] = snapshot(d)

    out["requests"] = requests(d)
    out["console_errors"] = [
        e["message"] for e in d.get_log("browser") if e.get("level") == "SEVERE"
    ]
    # The check itself must be able to see a request: one the page did not make (blocked
    # in the browser, so nothing leaves it).
    d.execute_script("fetch('http://127.0.0.1:9/probe').catch(function () {})")
    seen = []
    try:
        wait("the probe in the log", lambda: seen.extend(requests(d)) or
             any("127.0.0.1:9/probe" in u for u in seen), timeout=5.0)
        out["probe_seen"] = True
    except TimeoutError:
        out["probe_seen"] = False
    return out


def main():
    page, work, plan_path = sys.argv[1:4]
    plan = json.load(open(plan_path))
    root = tempfile.mkdtemp(prefix="review-page-", dir=work)
    downloads = os.path.join(root, "downloads")
    os.makedirs(downloads)
    d = start(os.path.join(root, "profile"), downloads)
    try:
        if plan.get("scenario") == "keyboard":
            out = keyboard_only(d, page, downloads, plan)
        else:
            out = annotate(d, page, downloads, root, plan)
    finally:
        d.quit()
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main()

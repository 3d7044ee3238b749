#!/usr/bin/env python3
"""Opens the curation report of `aigd qa --html DIR` in Debian's headless Chromium, as a curator
would, and prints what it shows as one JSON object: the summary line, a row per session (its id,
verdict, reasons, the reasons column's width and the lines each reason wraps onto, whether its plot loaded, with the plot's natural size), the requests the page
made other than file:, data: and blob:, and the browser console's errors.

tests/quality.rs checks these against what `aigd qa --json` says. This script only observes: it
fails on a driver error or a time-out, never on a value.

usage: qa_page.py INDEX_HTML [SCREENSHOT_PNG]

The browser is started as review_page.py starts it (Debian's chromedriver, no Selenium Manager,
the network blocked).
"""
import json
import os
import sys
import tempfile

import review_page

ROWS = """
return {
  summary: document.getElementById('summary').textContent,
  rows: Array.from(document.querySelectorAll('tr.session')).map(r => {
    const img = r.querySelector('img');
    return {
      session_id: r.dataset.session,
      verdict: r.querySelector('td.verdict').textContent,
      reasons: Array.from(r.querySelectorAll('li')).map(li => li.textContent),
      // How the reasons column is laid out: its width in CSS px, and the lines each reason
      // wraps onto (one client rect per line of its text).
      reasons_px: r.querySelector('td.reasons').getBoundingClientRect().width,
      reason_lines: Array.from(r.querySelectorAll('li')).map(li => {
        const range = document.createRange();
        range.selectNodeContents(li);
        return new Set(Array.from(range.getClientRects()).map(x => Math.round(x.top))).size;
      }),
      img_complete: img.complete,
      img_width: img.naturalWidth,
      img_height: img.naturalHeight,
    };
  }),
};
"""


def main():
    page = sys.argv[1]
    with tempfile.TemporaryDirectory() as profile, tempfile.TemporaryDirectory() as downloads:
        d = review_page.start(profile, downloads)
        try:
            d.get("about:blank")
            review_page.requests(d)  # drop the start page's own requests
            d.get("file://" + os.path.abspath(page))
            review_page.wait("every plot to load", lambda: d.execute_script(
                "return Array.from(document.images).every(i => i.complete)"))
            out = d.execute_script(ROWS)
            if len(sys.argv) > 2:
                d.save_screenshot(sys.argv[2])
            out["requests"] = review_page.requests(d)
            out["console_errors"] = [e["message"] for e in d.get_log("browser")
                                     if e["level"] == "SEVERE"]
        finally:
            d.quit()
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""The replay page of `host-sim view --html` in a real browser (Debian's Chromium, driven by
Playwright): it loads from the file with no console error and no network request, the slider
moves to chosen slots, and the UAV positions the page shows there equal the trace's; play
advances the slot; a UAV's decision panel shows its masks where the trace has decisions.

    python3 scripts/view_browser.py PAGE.html TRACE.jsonl [--episode N] [--screenshot OUT.png]

Exit 0 when every check holds, 1 with the failed check otherwise."""
import argparse
import json
import sys
from pathlib import Path

from playwright.sync_api import sync_playwright

CHROMIUM = "/usr/bin/chromium"
# As root in a closed network: no sandbox, no GPU, no background connections.
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def trace_slots(path, episode):
    slots = []
    with open(path) as f:
        for line in f:
            rec = json.loads(line)
            if rec.get("kind") == "slot" and rec.get("episode") == episode:
                slots.append(rec)
    return slots


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("page", help="the replay page host-sim view --html wrote")
    ap.add_argument("trace", help="the trace it was written from")
    ap.add_argument("--episode", type=int, default=0, help="the episode the page shows")
    ap.add_argument("--screenshot", help="save a screenshot of the page here")
    a = ap.parse_args()
    slots = trace_slots(a.trace, a.episode)
    if not slots:
        sys.exit(f"{a.trace}: no slot of episode {a.episode}")
    failures = []

    def check(ok, what):
        print(("ok   " if ok else "FAIL ") + what)
        if not ok:
            failures.append(what)

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        page = browser.new_page(viewport={"width": 1280, "height": 900})
        errors, requests = [], []
        page.on("console", lambda m: m.type == "error" and errors.append(m.text))
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.on("request", lambda r: not r.url.startswith("file:") and requests.append(r.url))
        page.goto(Path(a.page).resolve().as_uri())
        page.wait_for_selector("body[data-ready='1']", timeout=10000)
        check(page.locator("#slot").get_attribute("max") == str(len(slots)),
              f"the slider spans the trace's {len(slots)} slots")
        n_uav = len(slots[0]["uavs"])
        picks = sorted({1, len(slots) // 3, len(slots) // 2 + 7, len(slots)} - {0})
        for t in picks:
            page.locator("#slot").fill(str(t))
            shown = page.locator("#clock").inner_text()
            check(shown.startswith(f"slot {slots[t - 1]['t']} /"), f"slider at {t}: {shown!r}")
            for u in range(n_uav):
                row = page.locator(f"#uav-{u}")
                x = float(row.locator(".x").get_attribute("data-value"))
                y = float(row.locator(".y").get_attribute("data-value"))
                want = slots[t - 1]["uavs"][u]
                check((x, y) == (want["x"], want["y"]),
                      f"slot {t}, UAV {u}: page ({x}, {y}) = trace ({want['x']}, {want['y']})")
        # Play advances the timeline; pause stops it.
        page.locator("#slot").fill("1")
        page.locator("#play").click()
        page.wait_for_function("Number(document.getElementById('slot').value) > 3", timeout=5000)
        page.locator("#play").click()
        check(page.locator("#play").inner_text() == "Play", "play, then pause")
        has_decisions = "decision" in slots[0]["uavs"][0]
        page.locator("#slot").fill(str(len(slots) // 2))
        if has_decisions:
            strip = page.locator("#strip span").count()
            want = len(slots[len(slots) // 2 - 1]["uavs"][0]["decision"]["masks"]["sch"])
            check(strip == want, f"the scheduling mask shows {strip} of {want} entries")
            check(page.locator("#tra").count() == 1, "the trajectory head's table is shown")
        else:
            check("--trace-decisions" in page.locator("#decision").inner_text(),
                  "without decisions the panel says how to record them")
        if a.screenshot:
            page.screenshot(path=a.screenshot)
        check(not errors, f"no console error ({errors[:3]})")
        check(not requests, f"no network request ({requests[:3]})")
        browser.close()
    if failures:
        sys.exit(f"{len(failures)} check(s) failed")


if __name__ == "__main__":
    main()

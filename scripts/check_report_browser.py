#!/usr/bin/env python3
"""Open a pipeline report in headless Chromium and check that every figure decoded.

    python3 scripts/check_report_browser.py OUT/report/index.html

The report (scripts/pipeline_report.py) carries an inline script that, after the window's load
event, writes body[data-images-loaded] (images with complete && naturalWidth > 0) and
body[data-images-total], and lists its figure ids in <meta name="nanopress-figure-ids">. This
runs `chromium --headless --dump-dom` on the file and passes (exit 0) only if, in the DOM after
the script ran,
  * data-images-loaded == data-images-total == the number of <img> tags in the file, and > 0,
  * every figure id listed in the file is an element id of the DOM (and no figure is marked
    data-loaded="0").
It prints what it found either way. Exit 1: a check failed or the browser did not run; 2: usage;
77 (CTest's SKIP_RETURN_CODE): no chromium or chromium-browser on PATH ($CHROMIUM overrides).
"""
import html.parser
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile

SKIP = 77
BROWSER_TIMEOUT_S = 120


class Scan(html.parser.HTMLParser):
    """What the checks need from a page: <img> count, element ids, the figure-id list, body data
    attributes, and the figures the page's script marked as not decoded."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.images = 0
        self.ids = set()
        self.figure_ids = []
        self.listed_ids = None
        self.body = {}
        self.undecoded = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "img":
            self.images += 1
        if a.get("id"):
            self.ids.add(a["id"])
        if tag == "figure" and a.get("id"):
            self.figure_ids.append(a["id"])
            if a.get("data-loaded") == "0":
                self.undecoded.append(a["id"])
        if tag == "meta" and a.get("name") == "nanopress-figure-ids":
            self.listed_ids = (a.get("content") or "").split()
        if tag == "body":
            self.body = a

    handle_startendtag = handle_starttag


def scan(text):
    s = Scan()
    s.feed(text)
    s.close()
    return s


def find_browser():
    env = os.environ.get("CHROMIUM")
    if env:
        return shutil.which(env) or (env if os.access(env, os.X_OK) else None)
    return shutil.which("chromium") or shutil.which("chromium-browser")


def dump_dom(browser, path):
    """The DOM after load (and the virtual-time budget), as Chromium serializes it."""
    # A throw-away profile: no clash with a running browser or a parallel check, nothing left in ~.
    with tempfile.TemporaryDirectory(prefix="report-check-") as profile:
        cmd = [browser, "--headless", "--no-sandbox", "--disable-gpu", "--virtual-time-budget=10000",
               f"--user-data-dir={profile}", "--no-first-run", "--dump-dom", pathlib.Path(path).resolve().as_uri()]
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=BROWSER_TIMEOUT_S)
    return r.returncode, r.stdout, r.stderr


def as_int(v):
    try:
        return int(v)
    except (TypeError, ValueError):
        return None


def check(source, dom):
    """List of (ok, message) for the page source and the dumped DOM."""
    results = []
    n_img = source.images
    loaded, total = as_int(dom.body.get("data-images-loaded")), as_int(dom.body.get("data-images-total"))
    results.append((n_img > 0, f"<img> tags in the file: {n_img}"))
    results.append((loaded is not None and total is not None,
                    f"body data-images-loaded = {dom.body.get('data-images-loaded')}, "
                    f"data-images-total = {dom.body.get('data-images-total')}"
                    + ("" if loaded is not None and total is not None else " (the page's load script did not run)")))
    results.append((loaded == total == n_img and n_img > 0, f"decoded images: {loaded} of {total}, file has {n_img}"))
    listed = source.listed_ids if source.listed_ids is not None else source.figure_ids
    origin = "meta nanopress-figure-ids" if source.listed_ids is not None else "<figure id> in the file"
    missing = [i for i in listed if i not in dom.ids]
    results.append((bool(listed) and not missing,
                    f"figure ids listed ({origin}): {len(listed)}, present in the DOM: {len(listed) - len(missing)}"
                    + (f"; missing: {', '.join(missing)}" if missing else "")))
    results.append((not dom.undecoded, "figures marked not decoded: " + (", ".join(dom.undecoded) or "none")))
    return results


def main(argv):
    if len(argv) != 2 or argv[1] in ("-h", "--help"):
        print(__doc__.strip())
        return 0 if len(argv) == 2 else 2
    path = argv[1]
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            source = scan(f.read())
    except OSError as e:
        print(f"check_report_browser: cannot read {path}: {e}", file=sys.stderr)
        return 2
    browser = find_browser()
    if not browser:
        print("check_report_browser: SKIP: no chromium or chromium-browser on PATH "
              "(Debian: apt-get install chromium); the report was not checked in a browser")
        return SKIP
    print(f"browser: {browser}")
    try:
        rc, out, err = dump_dom(browser, path)
    except subprocess.TimeoutExpired:
        print(f"check_report_browser: FAIL: {browser} did not finish in {BROWSER_TIMEOUT_S} s")
        return 1
    if rc != 0 or "<body" not in out:
        tail = "\n".join(err.strip().splitlines()[-10:])
        print(f"check_report_browser: FAIL: {browser} exited {rc} without a DOM dump\n{tail}")
        return 1
    results = check(source, scan(out))
    for ok, message in results:
        print(("  ok    " if ok else "  FAIL  ") + message)
    passed = all(ok for ok, _ in results)
    print("check_report_browser: " + ("PASS" if passed else "FAIL") + f": {path}")
    return 0 if passed else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))

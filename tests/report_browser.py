"""A headless Chromium driven over the DevTools protocol on a pipe (`--remote-debugging-pipe`: JSON
messages separated by NUL bytes on file descriptors 3 and 4, so no websocket client is needed).

`load(path)` opens a page by its file:// URL, waits for its load event and returns what the tests
judge: every console message and exception the page caused (console.error, uncaught exceptions,
and the browser's own log entries: a resource that failed to load, a CSP violation), every <img>
with its natural size, the rows of the checks table as the browser shows them, the margins section
(its checks table, its Bode and Nyquist images, its explanation), the number of script elements,
and optionally a full-page PNG screenshot.
"""

from __future__ import annotations

import base64
import fcntl
import json
import os
import queue
import shutil
import subprocess
import tempfile
import threading
from dataclasses import dataclass, field
from pathlib import Path

INSTALL_HINT = ("chromium is not installed: apt-get install -y --no-install-recommends chromium "
                "(the README's set-up command installs it)")
REPLY_TIMEOUT = 120          # s: only a guard against a hung browser, never a measured figure

# A truncated PNG keeps its size (the header comes first) and "decodes" (img.decode() resolves):
# what is missing is drawn transparent. The report's plots are opaque, so every pixel must be.
_PAGE_FACTS = """function transparentPixels(img) {
  if (!img.naturalWidth) return -1;
  const c = document.createElement('canvas');
  c.width = img.naturalWidth; c.height = img.naturalHeight;
  const g = c.getContext('2d');
  g.drawImage(img, 0, 0);
  const px = g.getImageData(0, 0, c.width, c.height).data;
  let n = 0;
  for (let k = 3; k < px.length; k += 4) if (px[k] < 255) n++;
  return n;
}
JSON.stringify({
  images: Array.from(document.images, i => ({src: i.src.slice(0, 48), complete: i.complete,
                                              width: i.naturalWidth, height: i.naturalHeight,
                                              transparent: transparentPixels(i)})),
  scripts: document.scripts.length,
  checks: Array.from(document.querySelectorAll('#checks-table tr[data-check]'), tr => ({
    cells: Array.from(tr.cells, td => td.innerText), exact: tr.cells[2].dataset.figure})),
  specText: (document.getElementById('spec-text') || {textContent: null}).textContent,
  description: (document.querySelector('.description') || {textContent: null}).textContent,
  apiSymbols: Array.from(document.querySelectorAll('#api-table tr td:first-child'), td => td.innerText),
  margins: {
    checks: Array.from(document.querySelectorAll('#margins-table tr[data-check]'), tr => Array.from(tr.cells, td => td.innerText)),
    images: Array.from(document.querySelectorAll('#margins ~ figure img[data-kind]'), i => ({
      kind: i.dataset.kind, plant: i.dataset.plant, width: i.naturalWidth, height: i.naturalHeight,
      shownWidth: i.width, transparent: transparentPixels(i)})),
    what: (document.getElementById('margins-what') || {innerText: null}).innerText,
    notJudged: !!document.getElementById('margins-not-judged'),
    placeholder: !!document.getElementById('bode-placeholder')},
  title: document.title})"""


def find_chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        if shutil.which(name):
            return shutil.which(name)
    return None


@dataclass
class PageResult:
    errors: list[str] = field(default_factory=list)      # console errors, exceptions, error log entries
    facts: dict = field(default_factory=dict)
    screenshot: bytes | None = None


class Browser:
    def __init__(self, exe: str):
        self._tmp = tempfile.TemporaryDirectory(prefix="syncgen-chromium-")
        to_child_r, self._to_child = os.pipe()
        self._from_child, from_child_w = os.pipe()

        def wire():                      # in the child: our pipe ends become its fds 3 (in) and 4 (out)
            a, b = (fcntl.fcntl(fd, fcntl.F_DUPFD, 10) for fd in (to_child_r, from_child_w))
            os.dup2(a, 3)
            os.dup2(b, 4)

        self.proc = subprocess.Popen(
            [exe, "--headless=new", "--no-sandbox", "--remote-debugging-pipe", "--disable-gpu",
             "--no-first-run", "--no-default-browser-check", "--disable-extensions", "--hide-scrollbars",
             "--allow-file-access-from-files", f"--user-data-dir={self._tmp.name}", "about:blank"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            preexec_fn=wire, pass_fds=(3, 4))
        os.close(to_child_r)
        os.close(from_child_w)
        self._next, self._inbox = 0, queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        buf = b""
        while chunk := os.read(self._from_child, 1 << 16):
            buf += chunk
            *messages, buf = buf.split(b"\0")
            for m in messages:
                self._inbox.put(json.loads(m))
        self._inbox.put(None)

    def call(self, method: str, params: dict | None = None, session: str | None = None,
             events: list | None = None) -> dict:
        """Send one command and wait for its reply; the events that arrive meanwhile go to `events`."""
        self._next += 1
        msg = {"id": self._next, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self._to_child, json.dumps(msg).encode() + b"\0")
        while True:
            reply = self._inbox.get(timeout=REPLY_TIMEOUT)
            if reply is None:
                raise RuntimeError("chromium exited")
            if reply.get("id") == self._next:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply.get("result", {})
            if events is not None and "method" in reply:
                events.append(reply)

    def wait_for(self, method: str, events: list) -> None:
        while not any(e["method"] == method for e in events):
            event = self._inbox.get(timeout=REPLY_TIMEOUT)
            if event is None:
                raise RuntimeError("chromium exited")
            if "method" in event:
                events.append(event)

    def close(self) -> None:
        try:
            self.call("Browser.close")
        except (RuntimeError, OSError, queue.Empty):
            pass
        try:
            self.proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        os.close(self._to_child)
        self._tmp.cleanup()

    def load(self, path: str | Path, screenshot: bool = False, width: int = 1300) -> PageResult:
        """Open `path` in a new tab; the page's errors, facts and (optionally) a full-page screenshot."""
        events: list = []
        target = self.call("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = self.call("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
        for domain in ("Page", "Runtime", "Log"):
            self.call(f"{domain}.enable", session=session, events=events)
        self.call("Emulation.setDeviceMetricsOverride", {"width": width, "height": 900, "deviceScaleFactor": 1,
                                                          "mobile": False}, session=session, events=events)
        self.call("Page.navigate", {"url": Path(path).absolute().as_uri()}, session=session, events=events)
        self.wait_for("Page.loadEventFired", events)
        value = self.call("Runtime.evaluate", {"expression": _PAGE_FACTS, "returnByValue": True},
                          session=session, events=events)["result"]["value"]
        result = PageResult(facts=json.loads(value))
        if screenshot:
            shot = self.call("Page.captureScreenshot", {"format": "png", "captureBeyondViewport": True},
                             session=session, events=events)
            result.screenshot = base64.b64decode(shot["data"])
        result.errors = page_errors(events)
        self.call("Target.closeTarget", {"targetId": target}, events=events)
        return result


def page_errors(events: list) -> list[str]:
    """The console errors, uncaught exceptions and error log entries among DevTools events."""
    out = []
    for e in events:
        p = e.get("params", {})
        if e["method"] == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
            out.append("console." + p["type"] + ": " + " ".join(str(a.get("value", a.get("description")))
                                                              for a in p.get("args", [])))
        elif e["method"] == "Runtime.exceptionThrown":
            d = p.get("exceptionDetails", {})
            out.append("exception: " + str(d.get("exception", {}).get("description") or d.get("text")))
        elif e["method"] == "Log.entryAdded" and p.get("entry", {}).get("level") == "error":
            out.append(f"log ({p['entry'].get('source')}): {p['entry'].get('text')} {p['entry'].get('url', '')}")
    return out


def broken_images(facts: dict) -> list[dict]:
    """The images that did not load, have no size, or are not drawn whole (transparent pixels)."""
    return [i for i in facts["images"] if not i["complete"] or i["width"] <= 0 or i["height"] <= 0
            or i["transparent"] != 0]

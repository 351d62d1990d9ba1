"""A headless Chromium driven over the Chrome DevTools Protocol, with no Python dependency.

Why raw CDP over ``--remote-debugging-pipe`` rather than Selenium or Playwright:
the only thing the tests then need is a Chromium binary (Debian's ``chromium``),
so they skip for exactly one reason, "no Chromium". Selenium would add a PyPI
package and Debian's ``chromium-driver``, Playwright a PyPI package that wants to
download its own browser build (not possible here). The pipe transport (what
Puppeteer uses) needs no websocket client and no free TCP port: Chromium reads
NUL-terminated JSON commands on fd 3 and writes responses and events on fd 4.
"""

from __future__ import annotations

import base64
import fcntl
import json
import os
import select
import shutil
import subprocess
import time
from pathlib import Path
from typing import Any

__all__ = ["Browser", "Page", "find_chromium"]

_CANDIDATES = (
    "chromium",
    "chromium-browser",
    "google-chrome",
    "google-chrome-stable",
    "chrome",
    "chromium-headless-shell",
    "headless_shell",
)


def find_chromium() -> str | None:
    """``$AQUAROM_CHROMIUM``, else the first Chromium on ``PATH`` (``None`` if there is none)."""
    env = os.environ.get("AQUAROM_CHROMIUM")
    if env:
        return env if Path(env).exists() else shutil.which(env)
    # Debian's /usr/bin/chromium is a wrapper script; run the binary itself when it is there
    # (the wrapper only adds flags for a desktop session).
    real = Path("/usr/lib/chromium/chromium")
    if shutil.which("chromium") and real.exists():
        return str(real)
    for name in _CANDIDATES:
        found = shutil.which(name)
        if found:
            return found
    return None


def _high(fd: int) -> int:
    new = fcntl.fcntl(fd, fcntl.F_DUPFD, 10)
    os.close(fd)
    return new


class CDPError(RuntimeError):
    pass


class Browser:
    """One headless Chromium process; :meth:`new_page` opens a tab."""

    def __init__(self, exe: str, profile: Path, *, timeout: float = 60.0):
        self.timeout = timeout
        to_chrome_r, self._w = os.pipe()
        self._r, from_chrome_w = os.pipe()
        # move Chromium's ends above 9 so that putting them on 3 and 4 cannot clobber one another
        to_chrome_r, from_chrome_w = (_high(fd) for fd in (to_chrome_r, from_chrome_w))
        Path(profile).mkdir(parents=True, exist_ok=True)
        self._log = open(Path(profile) / "chromium.log", "wb")  # noqa: SIM115 - closed in close()
        self.log_path = Path(profile) / "chromium.log"
        args = [
            exe,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-dev-shm-usage",
            "--remote-debugging-pipe",
            f"--user-data-dir={profile}",
            "--no-first-run",
            "--no-default-browser-check",
            "--disable-extensions",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--disable-default-apps",
            "--mute-audio",
            "--hide-scrollbars",
            "--force-color-profile=srgb",
            "about:blank",
        ]
        # bash (not sh: dash has no multi-digit fds) puts the pipe ends on fds 3 and 4, then execs Chromium.
        script = f'exec "$0" "$@" 3<&{to_chrome_r} 4>&{from_chrome_w} {to_chrome_r}<&- {from_chrome_w}>&-'
        self.proc = subprocess.Popen(
            ["bash", "-c", script, *args],
            pass_fds=(to_chrome_r, from_chrome_w),
            stdin=subprocess.DEVNULL,
            stdout=self._log,
            stderr=self._log,
        )
        os.close(to_chrome_r)
        os.close(from_chrome_w)
        self._buf = b""
        self._next = 0
        self.events: dict[str | None, list[dict[str, Any]]] = {}
        self.call("Browser.getVersion")

    # -- transport ----------------------------------------------------------------------------
    def _send(self, msg: dict[str, Any]) -> None:
        data = json.dumps(msg).encode() + b"\0"
        while data:
            n = os.write(self._w, data)
            data = data[n:]

    def _recv(self, deadline: float) -> dict[str, Any]:
        while b"\0" not in self._buf:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError("no answer from Chromium in time")
            ready, _, _ = select.select([self._r], [], [], left)
            if ready:
                chunk = os.read(self._r, 1 << 20)
                if not chunk:
                    raise CDPError(f"Chromium closed the pipe; its log: {self.log_tail()}")
                self._buf += chunk
        raw, _, self._buf = self._buf.partition(b"\0")
        return json.loads(raw)

    def _dispatch(self, msg: dict[str, Any]) -> None:
        self.events.setdefault(msg.get("sessionId"), []).append(msg)

    def call(self, method: str, session: str | None = None, **params: Any) -> dict[str, Any]:
        self._next += 1
        msg: dict[str, Any] = {"id": self._next, "method": method, "params": params}
        if session:
            msg["sessionId"] = session
        self._send(msg)
        deadline = time.monotonic() + self.timeout
        while True:
            m = self._recv(deadline)
            if m.get("id") == self._next:
                if "error" in m:
                    raise CDPError(f"{method}: {m['error']}")
                return m.get("result", {})
            self._dispatch(m)

    def wait_event(self, method: str, session: str | None, *, timeout: float | None = None) -> dict[str, Any]:
        deadline = time.monotonic() + (timeout or self.timeout)
        while True:
            for i, e in enumerate(self.events.get(session, [])):
                if e.get("method") == method:
                    return self.events[session].pop(i)
            self._dispatch(self._recv(deadline))

    def log_tail(self) -> str:
        try:
            return self.log_path.read_text(errors="replace")[-2000:]
        except OSError:
            return ""

    # -- pages --------------------------------------------------------------------------------
    def new_page(self, width: int, height: int = 900) -> Page:
        target = self.call("Target.createTarget", url="about:blank")["targetId"]
        session = self.call("Target.attachToTarget", targetId=target, flatten=True)["sessionId"]
        page = Page(self, session, target)
        for domain in ("Page", "Runtime", "Log", "Network"):
            page.call(f"{domain}.enable")
        page.resize(width, height)
        return page

    def close(self) -> None:
        try:
            self.call("Browser.close")
        except Exception:  # noqa: BLE001 - closing anyway
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(timeout=10)
        for fd in (self._r, self._w):
            try:
                os.close(fd)
            except OSError:
                pass
        self._log.close()


class Page:
    """One tab: navigate, evaluate JavaScript, click, take screenshots, and what it logged or requested."""

    def __init__(self, browser: Browser, session: str, target: str):
        self.b, self.session, self.target = browser, session, target

    def call(self, method: str, **params: Any) -> dict[str, Any]:
        return self.b.call(method, self.session, **params)

    def resize(self, width: int, height: int = 900) -> None:
        # mobile=True below 800 px: the browser then lays the page out at 980 px unless the
        # page has a viewport meta, as a phone does.
        self.call(
            "Emulation.setDeviceMetricsOverride", width=width, height=height, deviceScaleFactor=1, mobile=width < 800
        )

    def goto(self, url: str) -> None:
        self.b.events[self.session] = []
        self.call("Page.navigate", url=url)
        self.b.wait_event("Page.loadEventFired", self.session)

    def eval(self, expression: str) -> Any:
        r = self.call("Runtime.evaluate", expression=expression, returnByValue=True, awaitPromise=True)
        if "exceptionDetails" in r:
            raise CDPError(f"{expression[:200]!r} raised: {r['exceptionDetails']}")
        return r["result"].get("value")

    def settle(self) -> None:
        """Let the page lay out and paint (two animation frames)."""
        self.eval("new Promise(r => requestAnimationFrame(() => requestAnimationFrame(() => r(true))))")

    def _events(self, *methods: str) -> list[dict[str, Any]]:
        return [e for e in self.b.events.get(self.session, []) if e.get("method") in methods]

    def console_errors(self) -> list[str]:
        """Uncaught exceptions, ``console.error``/``assert`` calls and error log entries since :meth:`goto`."""
        self.eval("0")  # drain pending events
        out = []
        for e in self._events("Runtime.exceptionThrown", "Runtime.consoleAPICalled", "Log.entryAdded"):
            p = e["params"]
            if e["method"] == "Runtime.exceptionThrown":
                out.append(json.dumps(p["exceptionDetails"])[:500])
            elif e["method"] == "Runtime.consoleAPICalled" and p["type"] in ("error", "assert"):
                out.append(json.dumps(p["args"])[:500])
            elif e["method"] == "Log.entryAdded" and p["entry"]["level"] == "error":
                out.append(f"{p['entry'].get('url', '')}: {p['entry']['text']}")
        return out

    def requests(self) -> list[str]:
        """URLs of every request the page made since :meth:`goto` (the page itself included)."""
        self.eval("0")
        return [e["params"]["request"]["url"] for e in self._events("Network.requestWillBeSent")]

    def failed_requests(self) -> list[str]:
        self.eval("0")
        return [json.dumps(e["params"])[:300] for e in self._events("Network.loadingFailed")]

    def click(self, selector: str) -> None:
        """A real mouse click at the centre of (the first line box of) the first element matching ``selector``."""
        rect = self.eval(
            f"(() => {{const el = document.querySelector({json.dumps(selector)});"
            "if (!el) return null; el.scrollIntoView({block: 'center'});"
            "const r = el.getClientRects()[0] || el.getBoundingClientRect();"  # first line box of a wrapped link
            "return [r.left + r.width / 2, r.top + r.height / 2];})()"
        )
        if rect is None:
            raise CDPError(f"nothing matches {selector!r}")
        x, y = rect
        for kind in ("mouseMoved", "mousePressed", "mouseReleased"):
            self.call("Input.dispatchMouseEvent", type=kind, x=x, y=y, button="left", clickCount=1)
        self.settle()

    def press(self, key: str, code: int) -> None:
        for kind in ("keyDown", "keyUp"):
            self.call("Input.dispatchKeyEvent", type=kind, key=key, code=key, windowsVirtualKeyCode=code)
        self.settle()

    def screenshot(self, path: Path, *, full: bool = False, max_height: int = 16000) -> Path:
        params: dict[str, Any] = {"format": "png"}
        if full:
            size = self.call("Page.getLayoutMetrics")["cssContentSize"]
            params.update(
                captureBeyondViewport=True,
                clip={"x": 0, "y": 0, "width": size["width"], "height": min(size["height"], max_height), "scale": 1},
            )
        data = base64.b64decode(self.call("Page.captureScreenshot", **params)["data"])
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
        return path

    def close(self) -> None:
        self.b.call("Target.closeTarget", targetId=self.target)

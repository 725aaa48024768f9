"""Open a page in headless Chromium, as a person would, to check it: its console errors, values
the page computes, a screenshot. Standard library only: Chromium is driven over its DevTools
pipe (``--remote-debugging-pipe``: JSON messages ended by a NUL byte, commands on the
browser's file descriptor 3, answers and events on 4). Chromium is not a Python package:
Debian's ``chromium`` (``apt-get install chromium``) or any Chrome on ``PATH``.
"""

from __future__ import annotations

import base64
import contextlib
import json
import os
import shutil
import signal
import subprocess
import tempfile
import time
from pathlib import Path
from types import TracebackType
from typing import Any

#: Names a Chromium may have on ``PATH``, tried in order.
CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


def find_chromium() -> str | None:
    """The path of a Chromium on this machine, or None."""
    for name in CHROMIUM_NAMES:
        found = shutil.which(name)
        if found:
            return found
    return None


class BrowserError(RuntimeError):
    """Chromium would not start, answer, or run a page's script."""


class Page:
    """One headless Chromium with one tab. Use as a context manager::

    with Page(width=1200, height=800) as page:
        page.open("file:///tmp/replay.html")
        page.wait_for("document.body.dataset.ready === '1'")
        page.screenshot("shot.png")
        assert not page.errors
    """

    def __init__(self, width: int = 1200, height: int = 800, chromium: str | None = None, timeout: float = 60.0):
        path = chromium or find_chromium()
        if path is None:
            raise BrowserError(f"no Chromium found on PATH ({', '.join(CHROMIUM_NAMES)}): apt-get install chromium")
        self.timeout = timeout
        #: console errors and uncaught exceptions of the page, as text, in order
        self.errors: list[str] = []
        #: every console message, as ``(level, text)``
        self.console: list[tuple[str, str]] = []
        self._profile = tempfile.TemporaryDirectory(prefix="cellular-ants-chromium-", ignore_cleanup_errors=True)
        to_browser_r, self._to_browser = os.pipe()
        self._from_browser, from_browser_w = os.pipe()
        # Chromium reads fd 3 and writes fd 4: dup the pipe ends to those numbers in the child
        args = [path, "--headless", "--no-sandbox", "--disable-gpu", "--remote-debugging-pipe"]
        args += [f"--user-data-dir={self._profile.name}", "--no-first-run", "--mute-audio", "about:blank"]

        def child_fds() -> None:  # pragma: no cover - runs in the child, before the fds it does not keep close
            read, write = os.dup(to_browser_r), os.dup(from_browser_w)  # out of the way of 3 and 4 first
            os.dup2(read, 3)
            os.dup2(write, 4)

        self._process = subprocess.Popen(
            args,
            pass_fds=(3, 4),
            preexec_fn=child_fds,  # the fds must be 3 and 4 in Chromium
            start_new_session=True,  # its helper processes in one group: close() stops them all
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        os.close(to_browser_r)
        os.close(from_browser_w)
        self._buffer = b""
        self._next_id = 0
        self._events: list[dict[str, Any]] = []
        try:
            target = self._call("Target.createTarget", {"url": "about:blank"})["targetId"]
            self._session = self._call("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
            for domain in ("Runtime", "Log", "Page"):
                self._call(f"{domain}.enable", session=True)
            metrics = {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": False}
            self._call("Emulation.setDeviceMetricsOverride", metrics, session=True)
        except BaseException:
            self.close()
            raise

    def __enter__(self) -> Page:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, error: BaseException | None, trace: TracebackType | None
    ) -> None:
        self.close()

    def close(self) -> None:
        """Stop Chromium and its helper processes, and remove its profile."""
        group = self._process.pid  # its own session: the group id is its pid
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(group, signal.SIGTERM)
        try:
            self._process.wait(10)
        except subprocess.TimeoutExpired:
            pass
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(group, signal.SIGKILL)  # whatever of the group is left, the main process or a helper
        self._process.wait()
        for fd in (self._to_browser, self._from_browser):
            with contextlib.suppress(OSError):
                os.close(fd)
        # a helper that has not exited yet may still write into the profile: try a few times
        for _ in range(20):
            shutil.rmtree(self._profile.name, ignore_errors=True)
            if not os.path.exists(self._profile.name):
                break
            time.sleep(0.1)
        self._profile.cleanup()

    # -- the protocol
    def _send(self, message: dict[str, Any]) -> None:
        data = json.dumps(message).encode() + b"\0"
        while data:
            data = data[os.write(self._to_browser, data) :]

    def _receive(self, deadline: float) -> dict[str, Any]:
        while b"\0" not in self._buffer:
            if time.monotonic() > deadline:
                raise BrowserError(f"Chromium did not answer within {self.timeout:.0f} s")
            chunk = os.read(self._from_browser, 1 << 16)
            if not chunk:
                raise BrowserError("Chromium closed its DevTools pipe")
            self._buffer += chunk
        message, _, self._buffer = self._buffer.partition(b"\0")
        parsed: dict[str, Any] = json.loads(message)
        return parsed

    def _call(self, method: str, params: dict[str, Any] | None = None, session: bool = False) -> dict[str, Any]:
        self._next_id += 1
        message: dict[str, Any] = {"id": self._next_id, "method": method, "params": params or {}}
        if session:
            message["sessionId"] = self._session
        self._send(message)
        deadline = time.monotonic() + self.timeout
        while True:
            reply = self._receive(deadline)
            if reply.get("id") == self._next_id:
                if "error" in reply:
                    raise BrowserError(f"{method}: {reply['error'].get('message')}")
                result: dict[str, Any] = reply.get("result", {})
                return result
            self._event(reply)

    def _event(self, message: dict[str, Any]) -> None:
        method, params = message.get("method"), message.get("params", {})
        if method == "Runtime.consoleAPICalled":
            text = " ".join(str(a.get("value", a.get("description", ""))) for a in params.get("args", []))
            self.console.append((params.get("type", ""), text))
            if params.get("type") in ("error", "assert"):
                self.errors.append(text)
        elif method == "Runtime.exceptionThrown":
            details = params.get("exceptionDetails", {})
            self.errors.append(str(details.get("exception", {}).get("description", details.get("text", ""))))
        elif method == "Log.entryAdded" and params.get("entry", {}).get("level") == "error":
            self.errors.append(str(params["entry"].get("text", "")))

    # -- what a test does
    def open(self, url: str | Path) -> None:
        """Load ``url`` (a path is opened as a file URL) and wait for its load event."""
        address = Path(url).resolve().as_uri() if isinstance(url, Path) else url
        self._call("Page.navigate", {"url": address}, session=True)
        self.wait_for("document.readyState === 'complete'")

    def evaluate(self, expression: str) -> Any:
        """The value of a JavaScript expression in the page (promises awaited)."""
        params = {"expression": expression, "returnByValue": True, "awaitPromise": True}
        result = self._call("Runtime.evaluate", params, session=True)
        if "exceptionDetails" in result:
            details = result["exceptionDetails"]
            raise BrowserError(f"{expression!r}: {details.get('exception', {}).get('description', details)}")
        return result.get("result", {}).get("value")

    def wait_for(self, condition: str, timeout: float | None = None) -> None:
        """Wait until the expression ``condition`` is true in the page."""
        deadline = time.monotonic() + (self.timeout if timeout is None else timeout)
        while not self.evaluate(f"Boolean({condition})"):
            if time.monotonic() > deadline:
                raise BrowserError(f"the page never met {condition!r}; its errors: {self.errors}")
            time.sleep(0.05)

    def screenshot(self, path: str | Path) -> Path:
        """A PNG of the viewport, written to ``path``."""
        data = self._call("Page.captureScreenshot", {"format": "png"}, session=True)["data"]
        path = Path(path)
        path.write_bytes(base64.b64decode(data))
        return path

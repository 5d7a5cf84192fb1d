"""A headless Chromium driven over the DevTools protocol, for the viewer tests.

Chromium is started with ``--remote-debugging-pipe``: it reads DevTools commands from its
file descriptor 3 and writes replies and events to descriptor 4, NUL-separated JSON. That
needs no network port and no package beyond the standard library. One browser serves
several screenshots (one page load, then seeking in the animation), which is faster and
more deterministic than one ``chromium --screenshot`` run per image.

WebGL renders in software with SwiftShader (``--use-angle=swiftshader
--enable-unsafe-swiftshader``).
"""

from __future__ import annotations

import base64
import contextlib
import fcntl
import io
import json
import os
import queue
import shutil
import signal
import subprocess
import tempfile
import threading
import time
from typing import Any

import numpy as np
import pytest

CANDIDATES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")

FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--no-default-browser-check",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-extensions",
    "--disable-dev-shm-usage",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--hide-scrollbars",
    "--mute-audio",
)


def chromium_executable() -> str:
    """Path of Chromium (``$RASMC_CHROMIUM`` or the first on PATH); fails the test if none."""
    env = os.environ.get("RASMC_CHROMIUM")
    if env:
        if shutil.which(env):
            return shutil.which(env)
        pytest.fail(f"RASMC_CHROMIUM={env!r} is not an executable.")
    for name in CANDIDATES:
        found = shutil.which(name)
        if found:
            return found
    pytest.fail(
        "The viewer tests need a headless Chromium, and none was found on PATH (looked for "
        f"{', '.join(CANDIDATES)}; or set RASMC_CHROMIUM). Install it, e.g. on Debian/Ubuntu: "
        "`apt-get install -y chromium`  (.ci/run does this)."
    )


class BrowserError(RuntimeError):
    """Chromium failed, or a DevTools command returned an error or timed out."""


class Browser:
    """One headless Chromium with one page (tab) of ``width`` × ``height`` CSS pixels."""

    def __init__(self, width: int = 800, height: int = 600, timeout: float = 30.0) -> None:
        self.timeout = timeout
        self._profile = tempfile.TemporaryDirectory(prefix="rasmc-chromium-")
        self._log = tempfile.TemporaryFile()
        self._next_id = 0
        self._replies: dict[int, dict] = {}
        self._events: queue.Queue[dict | None] = queue.Queue()
        self._lock = threading.Condition()
        self._proc = self._launch()
        self._reader = threading.Thread(target=self._read_loop, daemon=True)
        self._reader.start()
        try:
            target = self.send("Target.createTarget", {"url": "about:blank"})["targetId"]
            self.session = self.send(
                "Target.attachToTarget", {"targetId": target, "flatten": True}
            )["sessionId"]
            self.send("Page.enable", session=True)
            self.send("Runtime.enable", session=True)
            self.send("Network.enable", session=True)
            self.send(
                "Emulation.setDeviceMetricsOverride",
                {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": False},
                session=True,
            )
        except BaseException:
            self.close()
            raise

    # --------------------------------------------------------------- process
    def _launch(self) -> subprocess.Popen:
        to_browser_r, self._to_browser = os.pipe()
        self._from_browser, from_browser_w = os.pipe()
        placeholders = []
        # Keep descriptors 3 and 4 busy in this process while spawning so that
        # subprocess's internal error pipe cannot land on them in the child.
        for fd in (3, 4):
            try:
                os.fstat(fd)
            except OSError:
                placeholders.append(os.open(os.devnull, os.O_RDONLY))

        def to_fds_3_and_4() -> None:
            high_r = fcntl.fcntl(to_browser_r, fcntl.F_DUPFD, 100)
            high_w = fcntl.fcntl(from_browser_w, fcntl.F_DUPFD, 100)
            os.dup2(high_r, 3)
            os.dup2(high_w, 4)

        cmd = [
            chromium_executable(),
            *FLAGS,
            f"--user-data-dir={self._profile.name}",
            "--remote-debugging-pipe",
            "about:blank",
        ]
        try:
            proc = subprocess.Popen(
                cmd,
                stdin=subprocess.DEVNULL,
                stdout=self._log,
                stderr=self._log,
                pass_fds=(3, 4),
                preexec_fn=to_fds_3_and_4,
                start_new_session=True,
            )
        finally:
            for fd in placeholders:
                os.close(fd)
            os.close(to_browser_r)
            os.close(from_browser_w)
        return proc

    def log_tail(self, n: int = 3000) -> str:
        """The end of Chromium's own output (for error messages)."""
        self._log.seek(0)
        text = self._log.read().decode("utf-8", "replace")
        lines = [ln for ln in text.splitlines() if "dbus" not in ln]
        return "\n".join(lines)[-n:]

    def close(self) -> None:
        """End Chromium and remove its temporary profile."""
        with contextlib.suppress(OSError):
            os.close(self._to_browser)
        if self._proc.poll() is None:
            self._proc.terminate()
            try:
                self._proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait(timeout=5)
        # Chromium's helper processes (renderer, GPU, zygote) are in the session started
        # for it (its id is the browser's PID); end any that outlive the browser.
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(self._proc.pid, signal.SIGKILL)
        with contextlib.suppress(OSError):
            os.close(self._from_browser)
        self._log.close()
        self._profile.cleanup()

    def __enter__(self) -> Browser:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -------------------------------------------------------------- protocol
    def _read_loop(self) -> None:
        buf = io.BytesIO()
        while True:
            try:
                chunk = os.read(self._from_browser, 1 << 16)
            except OSError:
                chunk = b""
            if not chunk:
                break
            parts = chunk.split(b"\0")
            for k, part in enumerate(parts):
                buf.write(part)
                if k < len(parts) - 1:
                    message = json.loads(buf.getvalue())
                    buf = io.BytesIO()
                    with self._lock:
                        if "id" in message:
                            self._replies[message["id"]] = message
                            self._lock.notify_all()
                        else:
                            self._events.put(message)
        with self._lock:
            self._replies[-1] = {}
            self._lock.notify_all()

    def send(
        self, method: str, params: dict | None = None, *, session: bool = False, timeout=None
    ) -> dict:
        """Send a DevTools command and return its ``result``."""
        with self._lock:
            self._next_id += 1
            ident = self._next_id
        message: dict[str, Any] = {"id": ident, "method": method, "params": params or {}}
        if session:
            message["sessionId"] = self.session
        try:
            os.write(self._to_browser, json.dumps(message).encode() + b"\0")
        except OSError as exc:
            raise BrowserError(f"Chromium is gone ({exc}). Its output:\n{self.log_tail()}") from exc
        deadline = time.monotonic() + (timeout or self.timeout)
        with self._lock:
            while ident not in self._replies:
                if -1 in self._replies:
                    raise BrowserError(f"Chromium exited. Its output:\n{self.log_tail()}")
                left = deadline - time.monotonic()
                if left <= 0:
                    raise BrowserError(f"No reply to {method} within {timeout or self.timeout} s.")
                self._lock.wait(left)
            reply = self._replies.pop(ident)
        if "error" in reply:
            raise BrowserError(f"{method} failed: {reply['error']}")
        return reply.get("result", {})

    def events(self, method: str | None = None) -> list[dict]:
        """Take the DevTools events received so far (only those of ``method`` if given)."""
        out = []
        while True:
            try:
                event = self._events.get_nowait()
            except queue.Empty:
                return out
            if event is not None and (method is None or event.get("method") == method):
                out.append(event)

    # ------------------------------------------------------------------ page
    def evaluate(self, expression: str, *, await_promise: bool = False) -> Any:
        """Evaluate JavaScript in the page and return its (JSON) value."""
        result = self.send(
            "Runtime.evaluate",
            {"expression": expression, "returnByValue": True, "awaitPromise": await_promise},
            session=True,
        )
        if "exceptionDetails" in result:
            raise BrowserError(f"JavaScript error in {expression!r}: {result['exceptionDetails']}")
        return result.get("result", {}).get("value")

    def navigate(self, url: str) -> None:
        """Load ``url`` in the page."""
        result = self.send("Page.navigate", {"url": url}, session=True)
        if result.get("errorText"):
            raise BrowserError(f"Could not load {url}: {result['errorText']}")

    def wait_for(self, expression: str, timeout: float | None = None, what: str = "") -> Any:
        """Poll a JavaScript expression until it is truthy; return its value."""
        deadline = time.monotonic() + (timeout or self.timeout)
        last_error = None
        while time.monotonic() < deadline:
            try:
                value = self.evaluate(expression)
                if value:
                    return value
            except BrowserError as exc:  # e.g. the page is still loading
                last_error = exc
            time.sleep(0.1)
        raise BrowserError(
            f"Timed out after {timeout or self.timeout} s waiting for {what or expression}"
            f" (last error: {last_error}). Chromium output:\n{self.log_tail()}"
        )

    def next_frames(self, n: int = 3) -> None:
        """Wait until the page has drawn ``n`` more animation frames."""
        self.evaluate(
            f"new Promise(done => {{ let k = {int(n)}; const step = () => "
            "(--k > 0 ? requestAnimationFrame(step) : done(true)); "
            "requestAnimationFrame(step); })",
            await_promise=True,
        )

    def screenshot(self, path: str | os.PathLike | None = None) -> np.ndarray:
        """A PNG screenshot of the page as an RGB array ``(H, W, 3)``; saved if ``path``."""
        from PIL import Image

        data = base64.b64decode(
            self.send("Page.captureScreenshot", {"format": "png"}, session=True)["data"]
        )
        if path is not None:
            with open(path, "wb") as f:
                f.write(data)
        return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"))

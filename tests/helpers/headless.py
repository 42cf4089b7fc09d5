"""Headless Chromium (Debian's ``chromium`` package) for the tests that look at pages in a real
browser: the DOM after the page's scripts ran, and screenshots."""
from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
needs_chromium = pytest.mark.skipif(
    CHROMIUM is None, reason="no chromium on PATH (Debian: apt-get install chromium; .ci/run installs it)")


def _chromium(*args: str, budget_ms: int) -> subprocess.CompletedProcess:
    assert CHROMIUM is not None
    with tempfile.TemporaryDirectory() as profile:  # a fresh profile: tests may run side by side
        return subprocess.run(
            [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
             f"--user-data-dir={profile}", f"--virtual-time-budget={budget_ms}", *args],
            capture_output=True, text=True, timeout=180, env=_env(profile))


def _env(profile: str) -> dict:
    """Chromium's environment: its own temporary files (org.chromium.Chromium.*) in the
    profile, which is removed after it, not in the machine's /tmp."""
    return dict(os.environ, TMPDIR=profile)


def dump_dom(url: str, budget_ms: int = 5000) -> str:
    """The page's DOM as HTML once its scripts ran (``--dump-dom``)."""
    return _chromium("--dump-dom", url, budget_ms=budget_ms).stdout


def screenshot(url: str, png: Path, width: int = 1200, height: int = 900, budget_ms: int = 5000) -> Path:
    """A PNG of the page's first ``width`` x ``height`` pixels."""
    _chromium(f"--screenshot={png}", f"--window-size={width},{height}", url, budget_ms=budget_ms)
    assert png.is_file(), f"chromium wrote no screenshot {png}"
    return png


def evaluate_when(url: str, expression: str, done, timeout_s: float = 60.0):
    """Open ``url`` in headless Chromium and evaluate the JavaScript ``expression`` every half
    second (DevTools protocol, over tornado's websocket client) until ``done(value)``; the last
    value.  For pages drawn from a websocket after loading (a Bokeh server's), which
    ``--dump-dom`` does not wait for."""
    import asyncio
    import json
    import time
    import urllib.request

    from tornado.websocket import websocket_connect

    assert CHROMIUM is not None
    with tempfile.TemporaryDirectory() as profile:
        proc = subprocess.Popen([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
                                 f"--user-data-dir={profile}", "--remote-debugging-port=0",
                                 "--window-size=1200,900", "about:blank"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=_env(profile))
        try:
            active = Path(profile) / "DevToolsActivePort"
            end = time.monotonic() + timeout_s
            while not active.is_file() or not active.read_text().strip():
                assert time.monotonic() < end and proc.poll() is None, "chromium did not start"
                time.sleep(0.1)
            port = active.read_text().split()[0]
            pages = json.loads(urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list").read())
            ws_url = [p for p in pages if p.get("type") == "page"][0]["webSocketDebuggerUrl"]

            async def session():
                ws = await websocket_connect(ws_url)
                ids = iter(range(1, 10 ** 6))

                async def call(method, **params):
                    i = next(ids)
                    ws.write_message(json.dumps({"id": i, "method": method, "params": params}))
                    while True:
                        msg = json.loads(await ws.read_message())
                        if msg.get("id") == i:
                            return msg.get("result", {})

                await call("Page.navigate", url=url)
                value = None
                while time.monotonic() < end:
                    await asyncio.sleep(0.5)
                    res = await call("Runtime.evaluate", expression=expression, returnByValue=True)
                    value = res.get("result", {}).get("value")
                    if done(value):
                        break
                ws.close()
                return value

            return asyncio.run(session())
        finally:
            proc.terminate()
            proc.wait(timeout=30)

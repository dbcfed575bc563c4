"""A PNG of a page of the Prefect UI, as headless Chromium renders it (how docs/prefect-ui.png was made).

The UI is a single-page app that loads its data after the page: Chromium's ``--screenshot`` flag would
take the picture too early, so this drives Chromium through its DevTools protocol (``websockets``, which
Prefect installs): open the page, wait ``--wait`` seconds of real time, capture.

Usage (a server with a finished pipeline run: README, section Prefect)::

    python scripts/prefect_ui_screenshot.py http://127.0.0.1:4200/runs/flow-run/<id> docs/prefect-ui.png
"""

from __future__ import annotations

import argparse
import asyncio
import base64
import itertools
import json
import socket
import subprocess
import tempfile
import time
import urllib.request
from pathlib import Path

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--no-first-run", "--disable-sync", "--hide-scrollbars"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


async def _capture(ws_url: str, url: str, wait_s: float, width: int, height: int) -> bytes:
    import websockets

    ids = itertools.count(1)
    async with websockets.connect(ws_url, max_size=64 * 2**20) as ws:

        async def call(method: str, **params):
            n = next(ids)
            await ws.send(json.dumps({"id": n, "method": method, "params": params}))
            while True:
                msg = json.loads(await ws.recv())
                if msg.get("id") == n:
                    if "error" in msg:
                        raise RuntimeError(f"{method}: {msg['error']}")
                    return msg.get("result", {})

        await call("Emulation.setDeviceMetricsOverride", width=width, height=height, deviceScaleFactor=1,
                   mobile=False)
        await call("Page.enable")
        await call("Page.navigate", url=url)
        await asyncio.sleep(wait_s)
        shot = await call("Page.captureScreenshot", format="png")
    return base64.b64decode(shot["data"])


def screenshot(url: str, out: Path, wait_s: float = 15.0, width: int = 1600, height: int = 1000,
               chromium: str = "/usr/bin/chromium") -> Path:
    port = _free_port()
    with tempfile.TemporaryDirectory(prefix="anavi-chromium-") as profile:
        proc = subprocess.Popen([chromium, *FLAGS, f"--user-data-dir={profile}", f"--remote-debugging-port={port}",
                                 f"--window-size={width},{height}", "about:blank"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            deadline = time.monotonic() + 60
            while True:
                try:
                    with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=2) as r:
                        pages = [p for p in json.load(r) if p.get("type") == "page"]
                    if pages:
                        break
                except OSError:
                    pass
                if time.monotonic() > deadline:
                    raise RuntimeError("chromium did not open its DevTools port within 60 s")
                time.sleep(0.2)
            png = asyncio.run(_capture(pages[0]["webSocketDebuggerUrl"], url, wait_s, width, height))
        finally:
            proc.terminate()
            proc.wait(timeout=20)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_bytes(png)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("url")
    ap.add_argument("out", type=Path)
    ap.add_argument("--wait", type=float, default=15.0, help="seconds to let the page load its data")
    ap.add_argument("--width", type=int, default=1600)
    ap.add_argument("--height", type=int, default=1000)
    args = ap.parse_args()
    print(screenshot(args.url, args.out, args.wait, args.width, args.height))


if __name__ == "__main__":
    main()

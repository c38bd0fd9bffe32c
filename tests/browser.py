"""Driving Meshcat pages in headless Chromium through Selenium, for the recorder's tests.

Facts used (measured with Drake 1.51 and Debian's Chromium): every keydown is one click of the
button bound to its code, auto-repeats included, and no key-up reaches Meshcat; WebDriver does
not auto-repeat, CDP ``Input.dispatchKeyEvent`` with ``autoRepeat`` does (:func:`hold`); the
controls panel starts closed and its labels can be read from the DOM anyway
(:func:`gui_labels`); when the open panel is taller than the viewport, arrow keys and Space
scroll the page, so :func:`open_controls` also folds Meshcat's own "Scene" folder; a slow page
(large window, software rendering) delays key dispatch, so windows are 960 x 640. Quit the
browser before the Meshcat server ends: its destructor then returns at once.
"""

from __future__ import annotations

import ipaddress
import os
import queue
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import pytest

os.environ.setdefault("SE_AVOID_STATS", "true")  # Selenium Manager must not phone home

CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"
WINDOW = (960, 640)


def require_browser():
    """Skips the test (fails in CI) when Chromium, chromedriver or selenium is missing."""
    missing = [p for p in (CHROMIUM, CHROMEDRIVER) if not os.path.exists(p)]
    try:
        import selenium  # noqa: F401
    except ImportError:
        missing.append("the selenium package")
    if missing:
        if os.environ.get("CI"):
            pytest.fail(f"missing in CI: {missing} (.ci/run installs chromium and "
                        "chromium-driver; the dev extra has selenium)")
        pytest.skip(f"needs {', '.join(missing)}")


class Browser:
    """One headless Chromium with its own profile folder (quit it before the server ends)."""

    def __init__(self, width: int = WINDOW[0], height: int = WINDOW[1]):
        from selenium import webdriver
        from selenium.webdriver.chrome.options import Options
        from selenium.webdriver.chrome.service import Service

        self.profile = tempfile.mkdtemp(prefix="ipd-chromium-")
        options = Options()
        options.binary_location = CHROMIUM
        for flag in ("--headless=new", "--no-sandbox", "--disable-gpu",
                     "--enable-unsafe-swiftshader", "--use-angle=swiftshader",
                     f"--window-size={width},{height}", "--disable-background-networking",
                     "--disable-component-update", "--disable-sync", "--no-first-run",
                     f"--user-data-dir={self.profile}"):
            options.add_argument(flag)
        self.driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
        inner = self.driver.execute_script("return window.innerHeight")
        self.driver.set_window_size(width, height + (height - inner))  # viewport = W x H

    def quit(self) -> None:
        if self.driver is not None:
            self.driver.quit()
            self.driver = None
        shutil.rmtree(self.profile, ignore_errors=True)

    # -------------------------------------------------------------- the page
    def open(self, url: str, *, ready_label: str = "status:", timeout: float = 30.0) -> None:
        """Loads the page and waits for a GUI label starting with ``ready_label``."""
        self.driver.get(url)
        wait_until(lambda: any(lab.startswith(ready_label) for lab in self.labels()), timeout,
                   what=f"a label starting with {ready_label!r}")

    def labels(self) -> list[str]:
        """The labels of the controls panel (readable while it is closed)."""
        return self.driver.execute_script(
            "return Array.from(document.querySelectorAll('.dg.main li .property-name'))"
            ".map(e => e.textContent)")

    def label(self, prefix: str) -> str | None:
        """The first label starting with ``prefix``."""
        return next((lab for lab in self.labels() if lab.startswith(prefix)), None)

    def wait_label(self, prefix: str, contains: str = "", timeout: float = 10.0) -> str:
        """Waits for a label starting with ``prefix`` that contains ``contains``."""
        def found():
            return next((lab for lab in self.labels()
                         if lab.startswith(prefix) and contains in lab), None)
        return wait_until(found, timeout, what=f"label {prefix!r} containing {contains!r}")

    def open_controls(self) -> None:
        """What a person does once: opens the panel and folds Meshcat's "Scene" folder."""
        self.driver.execute_script(
            "document.querySelector('.dg.main .close-button').click();"
            "for (const t of document.querySelectorAll('.dg.main li.title'))"
            "  if (t.textContent === 'Scene') t.click();")

    def panel_height(self) -> int:
        return self.driver.execute_script(
            "return document.querySelector('.dg.main').offsetHeight")

    def scroll(self) -> list[int]:
        return self.driver.execute_script("return [window.scrollX, window.scrollY]")

    def screenshot(self, path: str | os.PathLike) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        self.driver.save_screenshot(str(path))
        return path

    # -------------------------------------------------------------- keys
    def press(self, key: str, n: int = 1, pause: float = 0.02) -> None:
        """``n`` presses of ``key`` (a character or a selenium Keys value), ``pause`` s apart."""
        from selenium.webdriver.common.action_chains import ActionChains

        chain = ActionChains(self.driver)
        for _ in range(n):
            chain.send_keys(key)
            if pause:
                chain.pause(pause)
        chain.perform()

    def type(self, keys: str, pause: float = 0.02) -> None:
        """Presses each character of ``keys`` once, in order."""
        from selenium.webdriver.common.action_chains import ActionChains

        chain = ActionChains(self.driver)
        for key in keys:
            chain.send_keys(key)
            if pause:
                chain.pause(pause)
        chain.perform()

    def hold(self, key: str, code: str, key_code: int, repeats: int, period: float = 0.04):
        """A held key as a browser sends it: one keydown, ``repeats`` auto-repeats, a keyup."""
        base = dict(key=key, code=code, windowsVirtualKeyCode=key_code,
                    nativeVirtualKeyCode=key_code)
        self.driver.execute_cdp_cmd("Input.dispatchKeyEvent", dict(type="rawKeyDown", **base))
        for _ in range(repeats):
            time.sleep(period)
            self.driver.execute_cdp_cmd("Input.dispatchKeyEvent",
                                        dict(type="rawKeyDown", autoRepeat=True, **base))
        self.driver.execute_cdp_cmd("Input.dispatchKeyEvent", dict(type="keyUp", **base))


def wait_until(predicate, timeout: float, *, period: float = 0.02, what: str = "condition"):
    """The first truthy value of ``predicate()`` within ``timeout`` s; AssertionError after."""
    t0 = time.monotonic()
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() - t0 > timeout:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(period)


def listen_addresses(port: int) -> list[str]:
    """IP addresses of the sockets listening on TCP ``port`` (from /proc/net/tcp and tcp6)."""
    out = []
    for path, v6 in (("/proc/net/tcp", False), ("/proc/net/tcp6", True)):
        if not os.path.exists(path):
            continue
        for line in Path(path).read_text().splitlines()[1:]:
            fields = line.split()
            ip_hex, port_hex = fields[1].split(":")
            if fields[3] != "0A" or int(port_hex, 16) != port:  # 0A = LISTEN
                continue
            if v6:  # four little-endian 32-bit words
                words = [bytes.fromhex(ip_hex[i:i + 8])[::-1] for i in range(0, 32, 8)]
                out.append(str(ipaddress.IPv6Address(b"".join(words))))
            else:
                out.append(str(ipaddress.IPv4Address(bytes.fromhex(ip_hex)[::-1])))
    return out


class RecorderProcess:
    """``ipd-drake record ...`` as a person runs it, in a subprocess; its output collected."""

    def __init__(self, *args: str, cwd: str | os.PathLike | None = None,
                 timeout: float = 60.0):
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        self.process = subprocess.Popen(
            [sys.executable, "-m", "ipd_drake.cli", "record", *args], cwd=cwd, env=env,
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        self.lines: list[str] = []
        self._queue: queue.Queue[str | None] = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()
        self.url = self.wait_output(r"Meshcat: (http://\S+)", timeout).group(1)
        self.port = int(self.url.rsplit(":", 1)[1].strip("/"))

    def _read(self) -> None:
        for line in self.process.stdout:
            self._queue.put(line.rstrip("\n"))
        self._queue.put(None)

    def wait_output(self, pattern: str, timeout: float) -> re.Match:
        """Waits for an output line matching ``pattern``; returns the match."""
        for line in self.lines:
            m = re.search(pattern, line)
            if m:
                return m
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout:
            try:
                line = self._queue.get(timeout=0.1)
            except queue.Empty:
                continue
            if line is None:
                break
            self.lines.append(line)
            m = re.search(pattern, line)
            if m:
                return m
        raise AssertionError(f"no output line matching {pattern!r}; output:\n{self.output}")

    def wait(self, timeout: float) -> int:
        """Waits for the process to end; returns its exit code (the output is collected)."""
        code = self.process.wait(timeout=timeout)
        while True:
            try:
                line = self._queue.get(timeout=1.0)
            except queue.Empty:
                break
            if line is None:
                break
            self.lines.append(line)
        return code

    @property
    def output(self) -> str:
        return "\n".join(self.lines)

    def kill(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait(timeout=10)

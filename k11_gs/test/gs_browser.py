"""Helpers of the ground station's browser tests: Playwright over Debian's chromium (its own
browser download is not used), a page with its console errors kept, the node's state."""
import json
import os
import shutil
import time
import urllib.request

import pytest

CHROMIUM = next((p for p in (shutil.which('chromium'), shutil.which('chromium-browser'),
                             '/usr/bin/chromium') if p and os.access(p, os.X_OK)), None)


def launch(playwright):
    """Headless chromium; --no-sandbox as root (chromium refuses its sandbox then)."""
    args = ['--no-sandbox'] if os.geteuid() == 0 else []
    return playwright.chromium.launch(executable_path=CHROMIUM, headless=True, args=args)


@pytest.fixture(scope='module')
def browser():
    if CHROMIUM is None:
        pytest.skip("no chromium on this machine (scripts/setup.sh installs Debian's chromium "
                    'where apt-get runs as root)')
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.skip('playwright is not installed (requirements/project.txt)')
    with sync_playwright() as playwright:
        b = launch(playwright)
        yield b
        b.close()


class Page:
    """A page of the ground station with its console errors and page errors kept."""

    def __init__(self, browser, url, viewport=(1400, 1000)):
        self.context = browser.new_context(viewport={'width': viewport[0],
                                                     'height': viewport[1]})
        self.page = self.context.new_page()
        self.errors = []
        self.page.on('console', lambda m: self.errors.append(m.text)
                     if m.type == 'error' else None)
        self.page.on('pageerror', lambda e: self.errors.append(str(e)))
        self.page.goto(url)
        self.page.wait_for_function(
            "document.getElementById('conn').textContent === 'connected'", timeout=20000)

    def text(self, selector):
        return self.page.inner_text(selector)

    def close(self):
        self.context.close()


def wait_for_url(path, timeout_s=60.0, proc=None):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if os.path.exists(path):
            return open(path, encoding='utf-8').read().strip()
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f'the process ended ({proc.returncode}) before {path}')
        time.sleep(0.1)
    raise AssertionError(f'no {path} within {timeout_s:g} s')


def base_of(url):
    return url.split('/?token=')[0]


def state(url):
    with urllib.request.urlopen(base_of(url) + '/api/state', timeout=10) as r:
        return json.load(r)


def wait_state(url, predicate, timeout_s=30.0, what='the state'):
    deadline = time.monotonic() + timeout_s
    last = None
    while time.monotonic() < deadline:
        last = state(url)
        if predicate(last):
            return last
        time.sleep(0.2)
    raise AssertionError(f'{what} not reached within {timeout_s:g} s; last t_s='
                         f"{last and last.get('t_s')}")

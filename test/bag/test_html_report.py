"""``inspect --html DIR`` writes one self-contained page that a browser shows with its figures."""

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from hysteresis_control.bag.html_report import PAGE_NAME
from hysteresis_control.cli import main

CONFIG = Path(__file__).resolve().parents[2] / "config" / "example_7_1.yaml"
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("html")
    assert main(["simulate", "--config", str(CONFIG), "--duration", "2", "--bag", str(tmp / "run"),
                 "--quiet"]) == 0
    assert main(["inspect", str(tmp / "run"), "--html", str(tmp / "out")]) == 0
    return tmp / "out" / PAGE_NAME


def test_page_is_self_contained(page):
    text = page.read_text()
    sources = re.findall(r'(?:src|href)="([^"]*)"', text)
    assert sources and all(s.startswith("data:image/png;base64,") for s in sources)
    assert "<table>" in text and "/reference" in text


@pytest.mark.skipif(not Path(CHROMIUM).exists(),
                    reason="needs Debian's chromium (apt-get install chromium; .ci/run does)")
def test_chromium_loads_the_page_and_finds_the_figures(page, tmp_path):
    command = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu",
               f"--user-data-dir={tmp_path / 'profile'}"]
    dom = subprocess.run([*command, "--dump-dom", page.as_uri()], capture_output=True, text=True,
                         timeout=120, check=True).stdout
    figures = re.findall(r'<img alt="([^"]+)" src="data:image/png;base64,', dom)
    assert len(figures) >= 2, dom[:500]
    shot = tmp_path / "page.png"
    subprocess.run([*command, f"--screenshot={shot}", "--window-size=1200,2400", page.as_uri()],
                   capture_output=True, timeout=120, check=True)
    import matplotlib.image

    # The text and tables are black and grey; only a drawn figure puts coloured lines on the page
    # (0.16 % of the first 1200 x 2400 pixels).
    pixels = matplotlib.image.imread(shot)[..., :3]
    colored = (pixels.max(axis=-1) - pixels.min(axis=-1) > 0.2).mean()
    assert colored > 0.0005, "the screenshot shows no plotted lines"

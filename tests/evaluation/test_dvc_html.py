"""``dvc plots show`` offline: the repository's HTML template carries Vega, Vega-Lite and Vega-Embed inline."""

import hashlib
import json
import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
HTML = ROOT / "anavi" / "evaluation" / "dvc_html"
TEMPLATE = HTML / "index.html"
CHROMIUM = Path("/usr/bin/chromium")


def test_dvc_config_names_the_template():
    from dvc.config import Config

    path = Config(dvc_dir=str(ROOT / ".dvc"), validate=True)["plots"]["html_template"]
    assert (ROOT / ".dvc" / path).resolve() == TEMPLATE.resolve()
    assert "dvc_plots/" in (ROOT / ".gitignore").read_text().splitlines()


def test_template_inlines_the_vendored_scripts_and_loads_nothing_remote():
    page = TEMPLATE.read_text(encoding="utf-8")
    assert "{plot_divs}" in page and "{scripts}" not in page  # no {scripts}: DVC's CDN tags are never injected
    assert not re.search(r"<script[^>]*\bsrc=", page)
    blocks = re.findall(r"<script>\n(.*?)\n</script>", page, flags=re.DOTALL)
    vendor = json.loads((HTML / "vendor.json").read_text())
    assert [v["package"] for v in vendor["scripts"]] == ["vega", "vega-lite", "vega-embed"]
    for block, v in zip(blocks, vendor["scripts"], strict=True):  # byte for byte the npm build files
        assert hashlib.sha256(block.encode()).hexdigest() == v["sha256"], v["package"]
    licences = (HTML / "THIRD_PARTY_LICENSES.txt").read_text()
    for name in vendor["bundled_packages"]:
        assert re.search(rf"^{re.escape(name)} \S+ \(", licences, flags=re.MULTILINE), f"no licence listed for {name}"


def render(tmp_path) -> Path:
    from dvc_render import VegaRenderer, render_html

    points = [{"epoch": e, "val_loss": 1.0 / (e + 1), "rev": "workspace"} for e in range(5)]
    plot = VegaRenderer(points, "val_loss", template="linear", x="epoch", y="val_loss")
    out = tmp_path / "dvc_plots" / "index.html"
    render_html([plot], out, html_template=str(TEMPLATE))
    return out


def test_rendered_page_has_no_cdn(tmp_path):
    page = render(tmp_path).read_text()
    assert "cdn.jsdelivr" not in page and "vegaEmbed('#val_loss'" in page


@pytest.mark.skipif(not CHROMIUM.exists(), reason="/usr/bin/chromium is not installed (headless rendering test)")
def test_chromium_draws_the_vega_plot_with_the_network_blocked(tmp_path):
    page = render(tmp_path)
    cmd = [str(CHROMIUM), "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-sync",
           "--disable-background-networking", "--disable-component-update", "--host-resolver-rules=MAP * ~NOTFOUND",
           f"--user-data-dir={tmp_path / 'chrome'}", "--virtual-time-budget=10000", "--dump-dom", page.as_uri()]
    dom = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False).stdout
    assert 'id="val_loss"' in dom.replace(" = ", "=")
    assert 'class="vega-embed' in dom and re.search(r'<canvas[^>]*class="marks"', dom), "vega-embed drew nothing"

"""Vendor Vega, Vega-Lite and Vega-Embed into the HTML template of ``dvc plots show`` (offline plots).

DVC's default page loads these three scripts from a CDN, so its Vega plots are blank without a
network.  This script fetches the packages from the npm registry (``npm pack``, pinned versions),
inlines their built ``build/*.min.js`` files, byte for byte, into
``anavi/evaluation/dvc_html/index.html`` (the template ``.dvc/config`` names as
``plots.html_template``), and writes beside it ``vendor.json`` (versions, npm integrity, SHA-256 of
each inlined script) and ``THIRD_PARTY_LICENSES.txt`` (the licence of every package the three
bundles contain, found from their source maps; ``npm install`` supplies the dependencies' licence
files).  The page then works from any folder, opened as a file, with no network.

Run from the repository root (needs ``npm``)::

    python scripts/vendor_vega.py            # rewrite the three files
"""

from __future__ import annotations

import hashlib
import json
import re
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

PACKAGES = {"vega": "5.33.1", "vega-lite": "5.23.0", "vega-embed": "6.29.0"}  # the last v5/v5/v6 lines,
# which read DVC's Vega-Lite v5 templates (dvc-render itself loads vega 5.20, vega-lite 5.2, vega-embed 6.18)
OUT = Path("anavi/evaluation/dvc_html")
MONOREPO_LICENCE_FROM = "vega-canvas"  # vega's own sub-packages ship no licence file; this one does

PAGE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
{{refresh_tag}}
<title>anavi: dvc plots</title>
<!-- The DVC plots template of anavi: Vega {vega}, Vega-Lite {vega_lite} and Vega-Embed {vega_embed} inlined
     from the npm registry (BSD-3-Clause; see THIRD_PARTY_LICENSES.txt and vendor.json beside this file),
     so that the page needs no network.  Written by scripts/vendor_vega.py; do not edit by hand. -->
{scripts}
<style>
body {{ font-family: sans-serif; margin: 1em 2em; }}
table {{ border-spacing: 15px; }}
img {{ max-width: 100%; }}
</style>
</head>
<body>
{{plot_divs}}
</body>
</html>
"""


def _run(cmd: list[str], cwd: Path) -> str:
    return subprocess.run(cmd, cwd=cwd, check=True, capture_output=True, text=True).stdout


def _bundled_packages(source_map: dict) -> set[str]:
    """Names of the npm packages a bundle was built from (its source map's ``node_modules/...`` sources)."""
    names = set()
    for src in source_map["sources"]:
        found = re.findall(r"node_modules/((?:@[^/]+/)?[^/]+)", src)
        if found:
            names.add(found[-1])
        elif m := re.match(r"(?:\.\./)+(vega-[a-z-]+)/", src):  # vega's monorepo sub-packages
            names.add(m.group(1))
    return names


def _licence_text(pkg_dir: Path) -> str | None:
    for f in sorted(pkg_dir.iterdir()):
        if re.match(r"(licen[cs]e|copying)", f.name, re.IGNORECASE) and f.is_file():
            return f.read_text(encoding="utf-8").strip()
    return None


def main() -> int:
    root = Path.cwd()
    if not (root / "anavi" / "evaluation").is_dir():
        print("run from the repository root", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory(prefix="anavi-vega-") as tmp:
        t = Path(tmp)
        specs = [f"{n}@{v}" for n, v in PACKAGES.items()]
        packed = json.loads(_run(["npm", "pack", "--json", *specs], t))
        scripts, vendor = [], []
        bundled: set[str] = set()
        for info in packed:
            name = info["name"]
            with tarfile.open(t / info["filename"]) as tar:
                tar.extractall(t / name, filter="data")
            build = t / name / "package" / "build"
            js = (build / f"{name}.min.js").read_bytes()
            bundled |= _bundled_packages(json.loads((build / f"{name}.min.js.map").read_text()))
            bundled.add(name)
            scripts.append(f"<!-- {name} {info['version']}: package/build/{name}.min.js -->\n<script>\n"
                           f"{js.decode('utf-8')}\n</script>")
            vendor.append({"package": name, "version": info["version"], "npm_integrity": info["integrity"],
                           "file": f"build/{name}.min.js", "bytes": len(js),
                           "sha256": hashlib.sha256(js).hexdigest()})
        (t / "deps").mkdir()
        _run(["npm", "init", "-y"], t / "deps")
        _run(["npm", "install", "--omit=dev", "--ignore-scripts", "--no-audit", "--no-fund", *specs], t / "deps")
        modules = t / "deps" / "node_modules"
        monorepo = _licence_text(modules / MONOREPO_LICENCE_FROM)
        groups: dict[str, list[str]] = {}
        for name in sorted(bundled):
            meta = json.loads((modules / name / "package.json").read_text())
            text = _licence_text(modules / name)
            if text is None and name.startswith("vega"):
                text = monorepo  # one licence for the vega monorepo (github.com/vega/vega)
            if text is None:
                raise SystemExit(f"{name}: no licence file in its npm package")
            groups.setdefault(text, []).append(f"{name} {meta['version']} ({meta.get('license')})")
    page = PAGE.format(vega=PACKAGES["vega"], vega_lite=PACKAGES["vega-lite"], vega_embed=PACKAGES["vega-embed"],
                       scripts="\n".join(scripts))
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "index.html").write_text(page, encoding="utf-8")
    (OUT / "vendor.json").write_text(json.dumps({"scripts": vendor, "bundled_packages": sorted(bundled)},
                                                indent=2) + "\n")
    parts = [("Third-party software inlined in index.html (the dvc plots template), by licence text.\n"
              "Packages from the npm registry; vega's sub-packages that ship no licence file carry the vega "
              f"monorepo's licence (as shipped in {MONOREPO_LICENCE_FROM}).  Versions are those npm resolves "
              "for the pinned packages today; a bundle may contain an earlier release of a dependency under "
              "the same licence.\n")]
    for text, names in groups.items():
        parts.append("=" * 78 + "\n" + "\n".join(names) + "\n" + "-" * 78 + "\n" + text + "\n")
    (OUT / "THIRD_PARTY_LICENSES.txt").write_text("\n".join(parts))
    print(f"wrote {OUT}/index.html ({len(page) / 1e6:.2f} MB), vendor.json, THIRD_PARTY_LICENSES.txt "
          f"({len(bundled)} packages in {len(groups)} licence texts)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Build the browser pages' assets: `npm ci` (package-lock.json pins every npm package), then copy what the pages
load into the Python package's static files (api/static/vendor/), which the installed package serves itself.

Run by `make assets` and, when the copy is missing, by the package build (setup.py), so `pip install .` from a
fresh clone ships them too. Needs Node.js's npm and the npm registry (or npm's cache), nothing at run time.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
VENDOR = ROOT / "api" / "static" / "vendor"
# npm package -> the files of it that the pages load (copied into VENDOR / package)
FILES = {
    "three": ["build/three.module.js", "build/three.core.js", "LICENSE"],
    # the 2D viewer's base map (api/static/map.js): the module loads its worker from next to itself
    "maplibre-gl": ["dist/maplibre-gl.mjs", "dist/maplibre-gl-worker.mjs", "dist/maplibre-gl.css", "LICENSE.txt"],
    "pmtiles": ["dist/pmtiles.js"],
}
STAMP = VENDOR / ".built"


def built() -> bool:
    return STAMP.exists() and all((VENDOR / pkg / Path(f).name).exists() for pkg, files in FILES.items() for f in files)


def build() -> None:
    npm = shutil.which("npm")
    if npm is None:
        raise SystemExit("error: npm not found: the headset page /xr needs three.js from npm (install Node.js >= 18 "
                         "with npm)")
    subprocess.run([npm, "ci", "--no-audit", "--no-fund", "--loglevel=error"], cwd=ROOT, check=True)
    shutil.rmtree(VENDOR, ignore_errors=True)
    for pkg, files in FILES.items():
        (VENDOR / pkg).mkdir(parents=True, exist_ok=True)
        for f in files:
            shutil.copy2(ROOT / "node_modules" / pkg / f, VENDOR / pkg / Path(f).name)
    STAMP.touch()


if __name__ == "__main__":
    build()
    print(f"assets: {', '.join(FILES)} in {VENDOR.relative_to(ROOT)}", file=sys.stderr)

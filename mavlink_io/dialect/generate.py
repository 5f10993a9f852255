"""Regenerate ``mavlink_io/dialect/mars.py`` from ``mars.xml`` with pymavlink's mavgen.

``python -m mavlink_io.dialect.generate [--check]``; with ``--check`` nothing is written and the exit status
says whether the committed module matches a fresh generation.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
XML = HERE / "mars.xml"
MODULE = HERE / "mars.py"


def generate_source() -> str:
    """Run mavgen (MAVLink 2, Python) on ``mars.xml`` and return the generated module's text."""
    import pymavlink
    from pymavlink.generator import mavgen

    definitions = Path(pymavlink.__file__).resolve().parent / "dialects" / "v20"
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for name in ("common.xml", "standard.xml", "minimal.xml"):
            shutil.copy(definitions / name, work / name)
        shutil.copy(XML, work / "mars.xml")
        opts = mavgen.Opts(
            output=str(work / "mars"), wire_protocol="2.0", language="Python3", validate=False
        )
        if not mavgen.mavgen(opts, [str(work / "mars.xml")]):
            raise RuntimeError("mavgen failed on mars.xml")
        text = (work / "mars.py").read_text(encoding="utf-8")
    # mavgen writes the generating machine's XML path into the header: keep the file machine-independent.
    lines = [ln for ln in text.splitlines(keepends=True) if "Generated from:" not in ln]
    return "".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare with the committed module, write nothing")
    args = parser.parse_args(argv)
    fresh = generate_source()
    if args.check:
        same = MODULE.exists() and MODULE.read_text(encoding="utf-8") == fresh
        print("dialect up to date" if same else "dialect differs from mars.xml: regenerate it")
        return 0 if same else 1
    MODULE.write_text(fresh, encoding="utf-8")
    print(f"wrote {MODULE.name} ({len(fresh)} bytes)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

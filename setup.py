"""The package build runs tools/assets.py first when the browser assets are missing (pyproject.toml has the rest)."""

import subprocess
import sys
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent


class BuildPyWithAssets(build_py):
    def run(self) -> None:
        sys.path.insert(0, str(ROOT / "tools"))
        import assets

        if not assets.built():
            subprocess.run([sys.executable, str(ROOT / "tools" / "assets.py")], check=True)
        super().run()


setup(cmdclass={"build_py": BuildPyWithAssets})

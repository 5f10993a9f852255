"""Hostile frames shared by the parser and bridge tests."""

from tests.tak.test_parse import HOSTILE

HOSTILE_FRAMES = [frame for frame, _ in HOSTILE.values()]

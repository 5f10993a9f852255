"""The benchmark report: one markdown table from the results of every benchmark, with the machine."""

from __future__ import annotations

import os
import platform
import sys
from collections.abc import Sequence
from datetime import UTC, datetime
from typing import Any

#: A p99 is reported only from at least this many samples (fewer: one or two samples decide it).
MIN_P99_SAMPLES = 1000

ROW_KEYS = ("figure", "value", "unit", "baseline", "baseline_value", "ratio", "goal", "met")


def machine_description() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    mem = ""
    try:
        with open("/proc/meminfo", encoding="utf-8") as f:
            kb = int(f.readline().split()[1])
            mem = f", {kb / 2**20:.0f} GiB RAM"
    except (OSError, ValueError, IndexError):
        pass
    return (f"{cpu}, {os.cpu_count()} cores{mem}; {platform.system()} {platform.release()}; "
            f"Python {sys.version.split()[0]}")


def _fmt(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "**no**"
    if isinstance(value, float):
        if value == 0:
            return "0"
        if abs(value) >= 1000:
            return f"{value:,.0f}"
        if abs(value) >= 10:
            return f"{value:.1f}"
        if abs(value) >= 0.01:
            return f"{value:.3g}"
        return f"{value:.2e}"
    return str(value)


def validate_result(result: dict[str, Any]) -> None:
    """A benchmark result is ``{"name": str, "rows": [row, ...]}``, each row with every key of ``ROW_KEYS``:
    ``value`` a number, ``baseline_value`` and ``ratio`` a number or None, ``met`` a bool or None."""
    if not isinstance(result.get("name"), str) or not isinstance(result.get("rows"), list) or not result["rows"]:
        raise ValueError("a benchmark result needs a 'name' and a non-empty list of 'rows'")
    for row in result["rows"]:
        missing = [k for k in ROW_KEYS if k not in row]
        if missing:
            raise ValueError(f"benchmark {result['name']}: a row lacks {', '.join(missing)}")
        where = f"benchmark {result['name']}, {row['figure']!r}"
        if not _is_number(row["value"]):
            raise ValueError(f"{where}: value must be a number, got {row['value']!r}")
        for key in ("baseline_value", "ratio"):
            if row[key] is not None and not _is_number(row[key]):
                raise ValueError(f"{where}: {key} must be a number or None, got {row[key]!r}")
        if row["met"] is not None and not isinstance(row["met"], bool):
            raise ValueError(f"{where}: met must be true, false or None, got {row['met']!r}")


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def render_table(results: Sequence[dict[str, Any]]) -> str:
    lines = ["| benchmark | figure | value | unit | baseline / peer (same run) | baseline value | ratio | goal | met |",
             "|---|---|---|---|---|---|---|---|---|"]
    for result in results:
        for row in result["rows"]:
            lines.append("| " + " | ".join([
                result["name"], str(row["figure"]), _fmt(row.get("value")), str(row.get("unit", "")),
                str(row.get("baseline") or "-"), _fmt(row.get("baseline_value")), _fmt(row.get("ratio")),
                str(row.get("goal") or "-"), _fmt(row.get("met")),
            ]) + " |")
    return "\n".join(lines)


def render_report(results: Sequence[dict[str, Any]], *, command: str, failures: Sequence[str] = ()) -> str:
    when = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    parts = [
        "# MARS benchmarks",
        "",
        f"Measured {when} on: {machine_description()}.",
        "",
        (f"Regenerate with `{command}`. Every ratio compares against a baseline or peer timed in the same run, "
         "because the machine is shared and absolute times drift from run to run. A ratio is value / baseline."),
        "",
        render_table(results),
        "",
    ]
    for result in results:
        notes = result.get("notes")
        if notes:
            parts += [f"**{result['name']}**: {notes}", ""]
    if failures:
        parts += ["## Benchmarks that did not run", ""] + [f"- {f}" for f in failures] + [""]
    return "\n".join(parts)


class ReportError(ValueError):
    """A file that :func:`update_report` cannot update (not a benchmark report)."""


_HEADER = "| benchmark | figure |"


def update_report(text: str, result: dict[str, Any], *, command: str) -> str:
    """``text``, a report :func:`render_report` wrote, with one benchmark measured again: its rows replaced where
    they stood (appended to the table if it had none), its note replaced (or added after the others), and a line
    under the first "Measured" line saying when this benchmark was re-measured and how. Every other benchmark's
    rows, notes and re-measured line are kept as they were."""
    name = result["name"]
    lines = text.split("\n")
    try:
        head = next(i for i, line in enumerate(lines) if line.startswith(_HEADER))
    except StopIteration:
        raise ReportError("no benchmark table in it (a report `mars bench all --report` writes)") from None
    end = head + 2
    while end < len(lines) and lines[end].startswith("| "):
        end += 1
    table = lines[head + 2:end]
    mine = [i for i, line in enumerate(table) if line.split(" | ", 1)[0] == f"| {name}"]
    new_rows = render_table([result]).split("\n")[2:]
    at = mine[0] if mine else len(table)
    kept = [line for i, line in enumerate(table) if i not in set(mine)]
    table = kept[:at] + new_rows + kept[at:]
    before, after = lines[:head + 2], lines[end:]
    note_prefix = f"**{name}**: "
    note = f"{note_prefix}{result['notes']}" if result.get("notes") else None
    old_note = [i for i, line in enumerate(after) if line.startswith(note_prefix)]
    if old_note:
        if note is None:
            del after[old_note[0]:old_note[0] + 2]
        else:
            after[old_note[0]] = note
    elif note is not None:
        notes = [i for i, line in enumerate(after) if line.startswith("**") and "**: " in line]
        at_note = notes[-1] + 2 if notes else 1
        after[at_note:at_note] = [note, ""]
    when = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    stamp = f"Re-measured alone: **{name}** at {when} (`{command}`)."
    before = [line for line in before if not line.startswith(f"Re-measured alone: **{name}** ")]
    measured = next((i for i, line in enumerate(before) if line.startswith("Measured ")), None)
    if measured is None:
        raise ReportError("no 'Measured ... on' line in it (a report `mars bench all --report` writes)")
    at_stamp = measured + 1
    while at_stamp < len(before) and before[at_stamp].startswith("Re-measured alone: "):
        at_stamp += 1
    before[at_stamp:at_stamp] = [stamp]
    return "\n".join(before + table + after)

"""Running SUMO's tools (netgenerate, netconvert, duarouter through randomTrips.py) from the eclipse-sumo wheel, and
making what they write reproducible: their header comment (a timestamp, the options, absolute paths) is dropped."""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

from agent.config_files import ConfigError

HEADER = re.compile(r"<!-- generated on .*?-->\n", re.DOTALL)


class ToolError(RuntimeError):
    """A SUMO tool failed; the message holds its last output lines."""


def sumo_home() -> Path:
    """Where the eclipse-sumo wheel keeps bin/ and tools/ (a ConfigError when it is not installed)."""
    try:
        import sumo  # the eclipse-sumo wheel
    except ImportError:
        raise ConfigError("generating networks needs the SUMO tools: pip install 'sumo-drive[sumo]' "
                          "(eclipse-sumo)") from None
    return Path(sumo.SUMO_HOME)


def sumo_version() -> str:
    """The version of the SUMO tools (part of what a generated network depends on)."""
    from importlib.metadata import version
    return version("eclipse-sumo")


def run_tool(name: str, args: list[str], cwd: Path) -> str:
    """Run bin/NAME or tools/NAME (a .py script) in `cwd` with file names relative to it; its output, or ToolError."""
    home = sumo_home()
    cmd = [sys.executable, str(home / "tools" / name)] if name.endswith(".py") else [str(home / "bin" / name)]
    env = dict(os.environ, SUMO_HOME=str(home))
    res = subprocess.run([*cmd, *map(str, args)], cwd=cwd, env=env, capture_output=True, text=True)
    if res.returncode != 0:
        tail = " | ".join((res.stdout + res.stderr).strip().splitlines()[-3:])
        raise ToolError(f"{name} failed ({res.returncode}): {tail}")
    return res.stdout + res.stderr


def strip_header(path: Path) -> None:
    """Drop SUMO's 'generated on' comment (timestamp, options, paths) so that the same input gives the same bytes."""
    text = path.read_text(encoding="utf-8")
    path.write_text(HEADER.sub("", text, count=1), encoding="utf-8", newline="\n")

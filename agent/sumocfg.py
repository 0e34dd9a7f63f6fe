"""A .sumocfg and the files it names, read without SUMO: plain or gzipped XML, several files per option, paths
relative to the configuration file (as SUMO resolves them).

A configuration's options may sit in any section (`<input><net-file value=.../></input>`) or directly under
`<configuration>`; a file option's value is a comma-separated list.
"""
from __future__ import annotations

import gzip
from pathlib import Path
from typing import IO
from xml.etree import ElementTree

from agent.config_files import ConfigError

GZIP_MAGIC = b"\x1f\x8b"
# SUMO's other names for the file options a configuration may use
SYNONYMS = {"net-file": ("n", "net"), "route-files": ("r", "routes"), "additional-files": ("a", "additional")}


def open_xml(path: Path) -> IO[bytes]:
    """A binary stream of the file's XML, decompressed when it is gzipped (SUMO reads either, whatever the name)."""
    with open(path, "rb") as f:
        gzipped = f.read(2) == GZIP_MAGIC
    return gzip.open(path, "rb") if gzipped else open(path, "rb")


def parse_xml(path: Path) -> ElementTree.Element:
    """The root element of a plain or gzipped XML file; a malformed file raises ConfigError naming file and line."""
    try:
        with open_xml(path) as f:
            return ElementTree.parse(f).getroot()
    except ElementTree.ParseError as exc:
        raise ConfigError(f"{path}:{exc.position[0]}: malformed XML") from None
    except (OSError, EOFError) as exc:  # a truncated or corrupt gzip stream
        raise ConfigError(f"{path}: cannot read ({exc})") from None


def check_xml(path: Path) -> None:
    """Read a plain or gzipped XML file through once (without keeping it): ConfigError naming file and line when it
    is malformed."""
    try:
        with open_xml(path) as f:
            for _, element in ElementTree.iterparse(f, events=("end",)):
                element.clear()
    except ElementTree.ParseError as exc:
        raise ConfigError(f"{path}:{exc.position[0]}: malformed XML") from None
    except (OSError, EOFError) as exc:  # a truncated or corrupt gzip stream
        raise ConfigError(f"{path}: cannot read ({exc})") from None


def read_config(path: Path) -> ElementTree.Element:
    """The parsed .sumocfg (its root element)."""
    try:
        return ElementTree.parse(path).getroot()
    except ElementTree.ParseError as exc:
        raise ConfigError(f"{path}:{exc.position[0]}: malformed XML ({exc.msg if hasattr(exc, 'msg') else exc})") \
            from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror})") from None


def option_values(root: ElementTree.Element) -> dict[str, str]:
    """Every option the configuration sets: name -> value (sections are only grouping)."""
    return {el.tag: el.get("value", "") for el in root.iter() if el is not root and el.get("value") is not None}


def file_names(value: str) -> list[str]:
    """The file names of a comma-separated option value."""
    return [name.strip() for name in value.split(",") if name.strip()]


def config_entries(sumocfg: Path, option: str, root: ElementTree.Element | None = None) -> list[tuple[str, Path]]:
    """(name as written, path resolved against the configuration's folder) of each file named for `option`."""
    root = read_config(sumocfg) if root is None else root
    options = option_values(root)
    value = next((options[name] for name in (option, *SYNONYMS.get(option, ())) if name in options), "")
    return [(name, sumocfg.parent / name) for name in file_names(value)]


def config_files(sumocfg: Path, option: str, root: ElementTree.Element | None = None) -> list[Path]:
    """The files a configuration names for `option` (e.g. 'route-files'), resolved against its folder."""
    return [path for _, path in config_entries(sumocfg, option, root)]


def net_file_of(sumocfg: Path) -> Path:
    """The (first) network file that a .sumocfg names; ConfigError when it names none or it is missing."""
    nets = config_entries(sumocfg, "net-file")
    if not nets:
        raise ConfigError(f"{sumocfg}: no <input><net-file value=...> given")
    name, path = nets[0]
    if not path.is_file():
        raise ConfigError(f"{sumocfg}: net-file '{name}' not found")
    return path


NULL_FILES = ("nul", "NUL", "/dev/null")
LOG_OPTIONS = ("message-log", "error-log")  # `log` itself is set by the simulator adapter


def is_output_option(name: str) -> bool:
    """Whether a SUMO option names a file SUMO writes (an output or a log)."""
    return name.endswith("-output") or name.endswith("-dump") or name in LOG_OPTIONS


def redirected_outputs(sumocfg: Path, folder: Path) -> list[str]:
    """Command-line options that send every output and log file the configuration sets into `folder` (by base
    name), so that a run writes nothing beside the scenario's files (which may be read-only)."""
    args = []
    for name, value in option_values(read_config(sumocfg)).items():
        if is_output_option(name) and value.strip() and value.strip() not in NULL_FILES:
            args += [f"--{name}", str(folder / Path(value.strip()).name)]
    return args

"""Serves a built board over HTTP on the loopback interface only: files inside the site folder and nothing else
(no directory listings, no path that leads out of the folder, symbolic links included)."""
from __future__ import annotations

import functools
import http.server
from pathlib import Path

from agent.config_files import ConfigError

HOST = "127.0.0.1"


class SiteHandler(http.server.SimpleHTTPRequestHandler):
    """Static files of one folder; a folder URL serves its index.html or 404, never a listing."""

    def list_directory(self, path):
        self.send_error(404, "No listing")
        return None

    def send_head(self):
        """404 for anything that resolves outside the site (a '..' the base class missed, a symbolic link)."""
        root = Path(self.directory).resolve()
        target = Path(self.translate_path(self.path)).resolve()
        if target != root and root not in target.parents:
            self.send_error(404, "File not found")
            return None
        return super().send_head()

    def log_message(self, format, *args):  # noqa: A002 (the base class's name)
        pass


def make_server(site: Path, port: int) -> http.server.ThreadingHTTPServer:
    """A server for the site on 127.0.0.1:port (port 0: any free port); a busy port is a ConfigError."""
    if not (site / "index.html").is_file():
        raise ConfigError(f"{site}: no board here (index.html missing)")
    handler = functools.partial(SiteHandler, directory=str(site.resolve()))
    try:
        return http.server.ThreadingHTTPServer((HOST, port), handler)
    except OSError as exc:
        raise ConfigError(f"--port {port}: cannot listen on {HOST} ({exc.strerror or exc})") from None

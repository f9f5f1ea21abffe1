"""`make lab` starts JupyterLab, and a chapter opened in it is a paired notebook whose save writes back.

Runs ``make lab`` (as whoever runs this: root needs ``--allow-root``, which the Makefile adds) on a copy of
the chapters in a temporary folder, waits for the server's port, then through the contents API:

1. opens a chapter (``.md``) as a notebook, and saves it unchanged: the ``.md`` stays byte for byte what it
   was (its header included) and the paired ``.ipynb`` is written beside it;
2. edits a markdown cell and gives a code cell an output, and saves: the edit is in the ``.md``, the output
   in the ``.ipynb``, and the chapter opened again has both;
3. opens the generated ``.ipynb`` of another chapter, edits it and saves: the edit reaches its ``.md``.

Then it stops the server (the process group it started, nothing else). Usage:
``python .ci/check_lab.py [MAKE_VAR=VALUE ...]``; exit status 0 when every check held.
"""

from __future__ import annotations

import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CHAPTER = "01_environments"  # opened as its .md
OTHER = "02_goal_exploration"  # opened as its generated .ipynb
START_TIMEOUT = 600  # seconds; the first `make lab` installs the [lab] extra


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for_port(port: int, proc: subprocess.Popen, timeout: float) -> float:
    """Seconds until something listens on ``port``; fails if ``proc`` ends first or after ``timeout``."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if proc.poll() is not None:
            raise RuntimeError(f"make lab exited with status {proc.returncode} before listening")
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1).close()
            return time.monotonic() - t0
        except OSError:
            time.sleep(0.5)
    raise RuntimeError(f"nothing listened on port {port} within {timeout:.0f} s")


class Contents:
    """The Jupyter server's contents API."""

    def __init__(self, port: int, token: str):
        self.base, self.token = f"http://127.0.0.1:{port}/api/contents", token

    def _call(self, method: str, path: str, body=None, query: str = ""):
        request = urllib.request.Request(f"{self.base}/{path}{query}", method=method,
                                         data=None if body is None else json.dumps(body).encode(),
                                         headers={"Authorization": f"token {self.token}",
                                                  "Content-Type": "application/json"})
        with urllib.request.urlopen(request, timeout=120) as response:
            return json.loads(response.read())

    def open(self, path: str) -> dict:
        return self._call("GET", path, query="?type=notebook&content=1")

    def save(self, path: str, notebook: dict) -> dict:
        return self._call("PUT", path, {"type": "notebook", "format": "json", "content": notebook})


def check(folder: Path, api: Contents) -> list[str]:
    """The checks on the served copy ``folder``; returns what went wrong (empty: all held)."""
    problems = []
    md, ipynb = folder / f"{CHAPTER}.md", folder / f"{CHAPTER}.ipynb"
    original = md.read_text()
    model = api.open(md.name)
    if model["type"] != "notebook" or not model["content"]["cells"]:
        return [f"{md.name} did not open as a notebook: type {model['type']!r}"]
    api.save(md.name, model["content"])
    if md.read_text() != original:
        problems.append(f"saving {md.name} unchanged rewrote it")
    if not ipynb.is_file():
        problems.append(f"saving {md.name} wrote no paired {ipynb.name}")
    notebook = model["content"]
    markdown = next(c for c in notebook["cells"] if c["cell_type"] == "markdown")
    code = next(c for c in notebook["cells"] if c["cell_type"] == "code")
    markdown["source"] = markdown["source"] + "\n\nAn edit made in JupyterLab."
    code["outputs"] = [{"output_type": "stream", "name": "stdout", "text": "an output kept by the pair\n"}]
    code["execution_count"] = 1
    api.save(md.name, notebook)
    if "An edit made in JupyterLab." not in md.read_text():
        problems.append(f"an edit saved in JupyterLab did not reach {md.name}")
    if "an output kept by the pair" in md.read_text():
        problems.append(f"an output was written into the text {md.name}")
    if "an output kept by the pair" not in ipynb.read_text():
        problems.append(f"the output was not kept in {ipynb.name}")
    reopened = api.open(md.name)["content"]
    if not any(c.get("outputs") for c in reopened["cells"] if c["cell_type"] == "code"):
        problems.append(f"{md.name} opened again lost its outputs")
    # The generated .ipynb of another chapter (make notebooks), edited, writes back to its .md.
    subprocess.run([sys.executable, "-m", "jupytext", "--quiet", "--to", "ipynb", str(folder / f"{OTHER}.md")],
                   check=True, cwd=folder)
    other = api.open(f"{OTHER}.ipynb")["content"]
    cell = next(c for c in other["cells"] if c["cell_type"] == "markdown")
    cell["source"] = cell["source"] + "\n\nEdited in the notebook."
    api.save(f"{OTHER}.ipynb", other)
    if "Edited in the notebook." not in (folder / f"{OTHER}.md").read_text():
        problems.append(f"an edit of {OTHER}.ipynb did not reach {OTHER}.md")
    return problems


def main(make_args: list[str]) -> int:
    work = Path(tempfile.mkdtemp(prefix="goalmap-lab-"))
    folder = work / "notebooks"
    folder.mkdir()
    for p in sorted((ROOT / "notebooks").glob("*.md")) + [ROOT / "notebooks" / "jupytext.toml"]:
        shutil.copy(p, folder / p.name)
    port, token = free_port(), secrets.token_hex(16)
    lab_args = f"--no-browser --port={port} --ServerApp.port_retries=0 --IdentityProvider.token={token}"
    log = (work / "lab.log").open("w")
    proc = subprocess.Popen(["make", "--no-print-directory", "lab", f"LAB_DIR={folder}", f"LAB_ARGS={lab_args}",
                             *make_args], cwd=ROOT, stdout=log, stderr=subprocess.STDOUT,
                            stdin=subprocess.DEVNULL, start_new_session=True)
    try:
        seconds = wait_for_port(port, proc, START_TIMEOUT)
        problems = check(folder, Contents(port, token))
    except Exception as exc:  # noqa: BLE001  (reported with the server's log)
        problems, seconds = [f"{type(exc).__name__}: {exc}"], None
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGTERM)  # the group `make lab` leads: make and its JupyterLab
            try:
                proc.wait(30)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        log.close()
    if problems:
        print((work / "lab.log").read_text()[-4000:], file=sys.stderr)
        for p in problems:
            print(f"check_lab: {p}", file=sys.stderr)
        return 1
    shutil.rmtree(work, ignore_errors=True)
    print(f"check_lab: make lab listened after {seconds:.1f} s (as uid {os.getuid()}); {CHAPTER}.md opened as a "
          f"notebook, saved unchanged byte for byte, edits written back to the .md and outputs kept in the .ipynb; "
          f"an edit of {OTHER}.ipynb reached its .md")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

"""Run the installed ``busopt`` executable as a user would: a real process, its exit code and output.

The executable is the console script next to the test interpreter (``.venv/bin/busopt``), so CLI tests
exercise what ``pip install`` put on the user's PATH, not ``python -m`` or an in-process ``main()``.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

#: The console script installed beside this interpreter.
BUSOPT = Path(sys.executable).with_name("busopt")


def busopt_executable() -> str:
    """Path of the installed ``busopt`` script (fails loudly when the package is not installed)."""
    if BUSOPT.exists():
        return str(BUSOPT)
    found = shutil.which("busopt")
    assert found, f"no busopt executable beside {sys.executable} or on PATH: install the package first"
    return found


def run_busopt(*args, cwd=None, timeout: float = 300.0, env=None) -> subprocess.CompletedProcess:
    """Run ``busopt ARGS...`` to completion; stdout and stderr captured as text, stdin closed."""
    return subprocess.run([busopt_executable(), *map(str, args)], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=timeout, stdin=subprocess.DEVNULL)


def interrupt_busopt(*args, when: str, sig=signal.SIGINT, cwd=None, timeout: float = 120.0, after: float = 0.0):
    """Start ``busopt ARGS...``, send ``sig`` ``after`` seconds after ``when`` appears on its stderr,
    wait for it to exit.

    Returns ``(returncode, stderr, seconds from the signal to the exit)``.
    """
    proc = subprocess.Popen([busopt_executable(), *map(str, args)], cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, stdin=subprocess.DEVNULL, text=True)
    lines, deadline = [], time.monotonic() + timeout
    try:
        for line in proc.stderr:
            lines.append(line)
            if when in line:
                break
            assert time.monotonic() < deadline, f"{when!r} never appeared on stderr:\n{''.join(lines)}"
        else:
            raise AssertionError(f"busopt ended before {when!r} appeared:\n{''.join(lines)}")
        time.sleep(after)  # e.g. until the command is inside a CasADi call
        sent = time.monotonic()
        os.kill(proc.pid, sig)
        _, rest = proc.communicate(timeout=timeout)
        return proc.returncode, "".join(lines) + rest, time.monotonic() - sent
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()

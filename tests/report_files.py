"""Reading what busopt writes: PNG metadata, and report.html as a real headless browser loads it."""

from __future__ import annotations

import re
import shutil
import struct
import subprocess
import zlib
from pathlib import Path

import pytest


def png_info(path: Path) -> dict:
    """Width, height [px], resolution [dots per inch, from pHYs] and text chunks of a PNG file."""
    data = Path(path).read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", path
    info = {"text": {}}
    pos = 8
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        kind, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            info["width"], info["height"] = struct.unpack(">II", body[:8])
        elif kind == b"pHYs":
            per_x, _, unit = struct.unpack(">IIB", body)
            assert unit == 1, "pHYs in pixels per metre"
            info["dpi"] = per_x * 0.0254
        elif kind == b"tEXt":
            key, _, value = body.partition(b"\0")
            info["text"][key.decode("latin-1")] = value.decode("latin-1")
        elif kind == b"iTXt":
            key, _, rest = body.partition(b"\0")
            compressed, rest = rest[0], rest[2:]
            _, _, rest = rest.partition(b"\0")  # language tag
            _, _, value = rest.partition(b"\0")  # translated keyword
            info["text"][key.decode("latin-1")] = (zlib.decompress(value) if compressed else value).decode("utf-8")
        pos += 12 + length
    return info


def chromium_binary() -> str:
    """The headless browser of the report test; its absence is a failure, not a skip."""
    for name in ("chromium", "chromium-browser"):
        found = shutil.which(name)
        if found:
            return found
    pytest.fail("no chromium or chromium-browser on PATH: the report.html test needs a real headless browser "
                "(Debian: apt-get install -y chromium; .ci/run installs it)")


#: Appended to a copy of the report: on load, writes each image's natural size into the DOM.
_SIZE_SCRIPT = (
    '<script>window.addEventListener("load", function () {'
    ' var sizes = []; for (const img of document.images) { sizes.push(img.naturalWidth + "x" + img.naturalHeight); }'
    ' var pre = document.createElement("pre"); pre.id = "image-sizes"; pre.textContent = sizes.join(" ");'
    " document.body.appendChild(pre); });</script>"
)


def rendered_image_sizes(html_file: Path, profile: Path) -> list[tuple[int, int]]:
    """Natural (width, height) of every image of ``html_file`` as headless Chromium loads it."""
    page = html_file.with_name("probe_" + html_file.name)
    page.write_text(html_file.read_text().replace("</body>", _SIZE_SCRIPT + "</body>"))
    proc = subprocess.run([chromium_binary(), "--headless", "--disable-gpu", "--no-sandbox", f"--user-data-dir={profile}",
                           "--virtual-time-budget=20000", "--dump-dom", page.as_uri()],
                          capture_output=True, text=True, timeout=180, stdin=subprocess.DEVNULL)
    match = re.search(r'<pre id="image-sizes">([^<]*)</pre>', proc.stdout)
    assert match, f"chromium did not run the probe (exit {proc.returncode}): {proc.stderr[-2000:]}"
    return [tuple(int(n) for n in size.split("x")) for size in match.group(1).split()]

"""Check that a report.html is self-contained and that every figure shows.

Run: ``python analysis/check_report_html.py OUT/report.html [--screenshot FILE]``.

Two checks:

* **static** (always): every ``<img>`` has a ``data:image/png;base64,`` source
  (no file or network reference), its bytes are a PNG that decodes
  (``matplotlib.image.imread``) to an image of non-zero size, and the page
  references nothing outside itself (no ``src=``/``href=`` to files or URLs);
* **browser** (when a Chromium is installed — Debian's ``chromium`` package,
  ``apt-get install chromium``): the page is opened headless with a checker
  script injected before ``</body>``; after the load event it records, for
  every image, ``complete`` and ``naturalWidth × naturalHeight`` into the
  DOM, which ``--dump-dom`` prints. Every image must have loaded with a
  non-zero size. ``--screenshot`` also saves a picture of the page.

Exit status 0 when the checks pass, 1 otherwise, 2 when the browser check
was asked for (``--browser``) and no browser is installed.
"""

from __future__ import annotations

import argparse
import base64
import io
import json
import re
import shutil
import subprocess
import sys
import tempfile
from html.parser import HTMLParser
from pathlib import Path

BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
_PREFIX = "data:image/png;base64,"
_PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


class _Collect(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.images: list[str] = []
        self.references: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        if tag == "img":
            self.images.append(a.get("src") or "")
        for key in ("src", "href"):
            v = a.get(key)
            if v and not v.startswith("data:") and not v.startswith("#") and tag != "img":
                self.references.append(v)


def static_check(html: str) -> list[tuple[int, int]]:
    """(height, width) of every embedded figure; raises ValueError if one is missing or bad."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.image as mpimg

    p = _Collect()
    p.feed(html)
    if not p.images:
        raise ValueError("no <img> in the page")
    if p.references:
        raise ValueError(f"the page references outside files: {p.references}")
    sizes = []
    for i, src in enumerate(p.images):
        if not src.startswith(_PREFIX):
            raise ValueError(f"image {i}: not an embedded PNG (src starts {src[:40]!r})")
        data = base64.b64decode(src[len(_PREFIX) :], validate=True)
        if not data.startswith(_PNG_MAGIC):
            raise ValueError(f"image {i}: not PNG data")
        img = mpimg.imread(io.BytesIO(data), format="png")
        if img.ndim < 2 or img.shape[0] == 0 or img.shape[1] == 0:
            raise ValueError(f"image {i}: decodes to an empty image {img.shape}")
        sizes.append((int(img.shape[0]), int(img.shape[1])))
    return sizes


def find_browser() -> str | None:
    """The path of an installed Chromium, or None."""
    for name in BROWSERS:
        path = shutil.which(name)
        if path:
            return path
    return None


_CHECKER = """<script>
window.addEventListener('load', function () {
  var out = Array.prototype.map.call(document.images, function (im) {
    return {complete: im.complete, w: im.naturalWidth, h: im.naturalHeight};
  });
  var pre = document.createElement('pre');
  pre.id = 'img-check';
  pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
});
</script>
"""

_FLAGS = (
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
)  # fmt: skip


def browser_check(
    html_path: Path, browser: str, screenshot: Path | None = None, timeout: float = 120.0
) -> list[dict[str, int | bool]]:
    """Open the page headless; the images' load state and natural sizes as the browser saw them."""
    html = html_path.read_text(encoding="utf-8")
    if "</body>" not in html:
        raise ValueError("no </body> in the page")
    with tempfile.TemporaryDirectory() as tmp:
        page = Path(tmp) / "page.html"
        page.write_text(html.replace("</body>", _CHECKER + "</body>", 1), encoding="utf-8")
        base = [browser, *_FLAGS, f"--user-data-dir={Path(tmp) / 'profile'}"]
        proc = subprocess.run(
            [*base, "--virtual-time-budget=10000", "--dump-dom", page.as_uri()],
            capture_output=True, text=True, timeout=timeout, check=False,
        )  # fmt: skip
        m = re.search(r'<pre id="img-check">(.*?)</pre>', proc.stdout, re.S)
        if m is None:
            raise ValueError(
                f"the browser printed no check (exit {proc.returncode}): {proc.stderr[-500:]}"
            )
        images = json.loads(m.group(1).replace("&quot;", '"'))
        if screenshot is not None:
            subprocess.run(
                [*base, "--window-size=1200,4000", f"--screenshot={screenshot.resolve()}",
                 html_path.resolve().as_uri()],
                capture_output=True, timeout=timeout, check=False,
            )  # fmt: skip
    return images


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("html", type=Path)
    ap.add_argument("--browser", action="store_true", help="fail if no browser is installed")
    ap.add_argument("--screenshot", type=Path, help="save a screenshot of the page (PNG)")
    args = ap.parse_args(argv)
    html = args.html.read_text(encoding="utf-8")
    try:
        sizes = static_check(html)
    except ValueError as exc:
        print(f"static check failed: {exc}")
        return 1
    print(f"static: {len(sizes)} embedded PNGs decode: {sizes}")
    exe = find_browser()
    if exe is None:
        print("browser: none installed (apt-get install chromium)")
        return 2 if args.browser else 0
    images = browser_check(args.html, exe, args.screenshot)
    bad = [i for i, im in enumerate(images) if not (im["complete"] and im["w"] > 0 and im["h"] > 0)]
    print(f"browser ({exe}): {len(images)} images, loaded: {[(im['w'], im['h']) for im in images]}")
    if len(images) != len(sizes) or bad:
        print(f"browser check failed: images {bad} did not show")
        return 1
    if args.screenshot is not None:
        print(f"screenshot: {args.screenshot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

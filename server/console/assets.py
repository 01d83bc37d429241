"""What the console serves besides viser's own client, read from the `web_assets/` folder (the
data-only package `houston.web_assets`): the brand (title, colour, logo), the help text, and the
page of the latest evaluation report.

viser 1.1's web server serves only its own client, and its page title is fixed ("Viser"), so
nothing here gets a URL of its own: the logo travels as a data URL in the titlebar, the title
labels the control panel, and help and report are markdown in the GUI with the report's plots
inlined as data URLs.
"""

from __future__ import annotations

import base64
import re
import tomllib
from dataclasses import dataclass
from importlib.resources import files
from importlib.resources.abc import Traversable
from pathlib import Path

from viser.theme import TitlebarConfig

from houston.core.errors import ConfigError

__all__ = [
    "BRAND_FILE",
    "REPORT_FILE",
    "WEB_ASSETS",
    "ConsoleAssets",
    "checkout_report",
    "latest_report",
    "load_assets",
    "report_page",
    "web_assets_root",
]

WEB_ASSETS = "houston.web_assets"
BRAND_FILE = "brand.toml"
REPORT_FILE = "report.md"
_FIELDS = ("product", "title", "tagline", "primary_color", "dark_mode", "logo", "logo_dark", "help")
_HEX = re.compile(r"#[0-9a-fA-F]{6}")
_HEADING = re.compile(r"^(#{1,4}) ", re.MULTILINE)
_IMAGE = re.compile(r"!\[([^\]]*)\]\(([^)\s]+)\)")
_MIME = {".png": "image/png", ".jpg": "image/jpeg", ".jpeg": "image/jpeg", ".svg": "image/svg+xml"}


@dataclass(frozen=True)
class ConsoleAssets:
    """The brand and help text, as the console shows them; `source` names the brand file in errors."""

    product: str
    title: str
    tagline: str
    primary_color: str
    dark_mode: bool
    logo_svg: str
    logo_dark_svg: str
    help_md: str
    source: str = f"web_assets/{BRAND_FILE}"

    def __post_init__(self) -> None:
        for name in ("product", "title", "tagline", "help_md"):
            value = getattr(self, name)
            if not isinstance(value, str) or not value.strip():
                raise ConfigError(f"{self.source}: {name}: must be a non-empty string, got {value!r}")
        if not isinstance(self.primary_color, str) or not _HEX.fullmatch(self.primary_color):
            raise ConfigError(f"{self.source}: primary_color: '#rrggbb' expected, got {self.primary_color!r}")
        if not isinstance(self.dark_mode, bool):
            raise ConfigError(f"{self.source}: dark_mode: true or false, got {self.dark_mode!r}")
        for name in ("logo_svg", "logo_dark_svg"):
            svg = getattr(self, name)
            if not isinstance(svg, str) or "<svg" not in svg or not svg.rstrip().endswith("</svg>"):
                raise ConfigError(f"{self.source}: {name.removesuffix('_svg')}: not an SVG document")

    @property
    def brand_rgb(self) -> tuple[int, int, int]:
        """The primary colour as viser's `brand_color` (8-bit RGB)."""
        h = self.primary_color.lstrip("#")
        return int(h[0:2], 16), int(h[2:4], 16), int(h[4:6], 16)

    def logo_url(self, dark: bool = False) -> str:
        """The logo as a `data:` URL (the browser gets no separate file)."""
        svg = self.logo_dark_svg if dark else self.logo_svg
        return "data:image/svg+xml;base64," + base64.b64encode(svg.encode()).decode()

    def titlebar(self) -> TitlebarConfig:
        """viser's titlebar: the logo (light and dark variants), no link buttons."""
        return {
            "buttons": None,
            "image": {
                "image_url_light": self.logo_url(),
                "image_url_dark": self.logo_url(dark=True),
                "image_alt": self.title,
                "href": None,
            },
        }


def web_assets_root() -> Traversable:
    """The installed `web_assets/` folder."""
    return files(WEB_ASSETS)


def load_assets(root: Traversable | Path | None = None) -> ConsoleAssets:
    """Read `brand.toml` and the files it names from `root` (default: the installed web_assets)."""
    root = web_assets_root() if root is None else root
    source = f"{root.name}/{BRAND_FILE}"
    try:
        data = tomllib.loads(root.joinpath(BRAND_FILE).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"{source}: missing") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{source}: not valid TOML: {str(exc).splitlines()[0]}") from None
    unknown, missing = sorted(set(data) - set(_FIELDS)), [f for f in _FIELDS if f not in data]
    if unknown or missing:
        raise ConfigError(f"{source}: unknown keys {unknown}, missing keys {missing}")

    def text(key: str) -> str:
        name = data[key]
        if not isinstance(name, str) or not name or "/" in name or "\\" in name or name.startswith("."):
            raise ConfigError(f"{source}: {key}: a file name in the same folder, got {name!r}")
        try:
            return root.joinpath(name).read_text(encoding="utf-8")
        except (FileNotFoundError, UnicodeDecodeError) as exc:
            raise ConfigError(f"{source}: {key}: cannot read {name!r} ({type(exc).__name__})") from None

    return ConsoleAssets(
        product=data["product"],
        title=data["title"],
        tagline=data["tagline"],
        primary_color=data["primary_color"],
        dark_mode=data["dark_mode"],
        logo_svg=text("logo"),
        logo_dark_svg=text("logo_dark"),
        help_md=text("help"),
        source=source,
    )


def checkout_report() -> Path | None:
    """The committed evaluation report `docs/eval/report.md` of the source checkout the package
    runs from (an editable install); None in an installed wheel, which does not ship docs/."""
    here = web_assets_root()
    if not isinstance(here, Path):
        return None
    path = here.parent / "docs" / "eval" / REPORT_FILE
    return path if path.is_file() else None


def latest_report(runs_root: Path) -> Path | None:
    """The newest `report.md` of an evaluation under `runs_root`, else the checkout's committed
    one, else None."""
    found = sorted(Path(runs_root).rglob(REPORT_FILE), key=lambda p: p.stat().st_mtime, reverse=True)
    return found[0] if found else checkout_report()


def _inline(match: re.Match[str], folder: Path) -> str:
    alt, target = match.group(1), match.group(2)
    if target.startswith(("http:", "https:", "data:")):
        return match.group(0)
    path = folder / target
    mime = _MIME.get(path.suffix.lower())
    if mime is None or not path.is_file():
        return f"*({alt or target}: image missing)*"
    return f"![{alt}](data:{mime};base64,{base64.b64encode(path.read_bytes()).decode()})"


def report_page(runs_root: Path) -> str:
    """The latest evaluation report as self-contained markdown (plots inlined), headed by where
    it came from; a line saying how to make one when there is none."""
    path = latest_report(runs_root)
    if path is None:
        return (
            f"No evaluation report under `{runs_root}` yet: "
            f"`houston eval all --out {Path(runs_root) / 'eval-all'}` writes one."
        )
    body = _IMAGE.sub(lambda m: _inline(m, path.parent), path.read_text(encoding="utf-8"))
    body = _HEADING.sub(r"##\1 ", body)  # two levels down: it sits in a folder of the Help tab
    return f"*From `{path}`*\n\n{body}"

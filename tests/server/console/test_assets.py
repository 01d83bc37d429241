"""web_assets/: the files ship in the package, the loader refuses a damaged brand file, and the
console serves them: theme with the brand colour and logo, the panel title, the Help tab with
the help text (which names every keyboard shortcut and button the console has) and the latest
evaluation report."""

from __future__ import annotations

import base64
import re
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path
from typing import Any

import pytest

from houston.core.errors import ConfigError
from houston.server.console import assets
from houston.server.console.app import ConsoleApp
from houston.server.console.assets import ConsoleAssets, load_assets, report_page, web_assets_root
from houston.server.console.console_config import ConsoleConfig
from houston.server.console.driver import ConsoleDriver
from houston.server.console.headless import HeadlessConsole
from houston.server.console.review import ReviewSession
from houston.sim.rig import sim_rig
from houston.sim.world import SimWorld
from tests.conftest import free_port

ROOT = Path(__file__).resolve().parents[3]
FILES = ("__init__.py", "brand.toml", "help.md", "logo.svg", "logo_dark.svg", "signin.html")


class RecordingClient(ConsoleDriver):
    """The scripted client, also keeping every message the console sent (theme, commands...)."""

    def __init__(self, url: str) -> None:
        self.messages: list[dict[str, Any]] = []
        super().__init__(url)

    def _apply(self, frame: list[dict[str, Any]]) -> None:
        with self._lock:
            self.messages += frame
        super()._apply(frame)

    def of(self, kind: str) -> list[dict[str, Any]]:
        with self._lock:
            return [m for m in self.messages if m.get("type") == kind]


# ---------------------------------------------------------------------- files and loader
def test_the_installed_package_holds_the_web_assets():
    root = web_assets_root()
    for name in FILES:
        assert root.joinpath(name).is_file(), name
        assert root.joinpath(name).read_bytes() == (ROOT / "web_assets" / name).read_bytes()
    patterns = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]
    shipped = patterns["houston.web_assets"]
    for path in (ROOT / "web_assets").iterdir():  # every data file is covered by package-data
        if path.is_file() and path.suffix != ".py":
            assert any(path.match(p) for p in shipped), f"{path.name} would not be in a wheel"


def test_the_brand_file_loads():
    brand = load_assets()
    assert brand.product == "HOUSTON" and brand.title
    assert re.fullmatch(r"#[0-9a-f]{6}", brand.primary_color)
    assert all(0 <= c <= 255 for c in brand.brand_rgb)
    assert "HOUSTON" in brand.logo_svg and "HOUSTON" in brand.logo_dark_svg
    url = brand.logo_url()
    assert base64.b64decode(url.split(",", 1)[1]).decode() == brand.logo_svg


def _damage(tmp_path: Path, edit) -> Path:
    root = tmp_path / "web_assets"
    shutil.copytree(ROOT / "web_assets", root)
    edit(root)
    return root


def _sub(name: str, old: str, new: str):
    def edit(root: Path) -> None:
        text = (root / name).read_text()
        assert old in text
        (root / name).write_text(text.replace(old, new))

    return edit


@pytest.mark.parametrize(
    ("edit", "says"),
    [
        (_sub("brand.toml", 'product = "HOUSTON"', 'product = "HOUSTON'), "not valid TOML"),
        (_sub("brand.toml", '"#0e7c86"', '"teal"'), "primary_color"),
        (_sub("brand.toml", "dark_mode = false", 'dark_mode = "no"'), "dark_mode"),
        (_sub("brand.toml", 'title = "HOUSTON console"', 'title = ""'), "title"),
        (_sub("brand.toml", 'help = "help.md"', 'halp = "help.md"'), "missing keys ['help']"),
        (_sub("brand.toml", 'logo = "logo.svg"', 'logo = "../logo.svg"'), "logo"),
        (lambda root: (root / "logo_dark.svg").unlink(), "logo_dark"),
        (lambda root: (root / "logo.svg").write_text("<html></html>"), "logo: not an SVG"),
        (lambda root: (root / "help.md").write_text("  \n"), "help_md"),
        (lambda root: (root / "brand.toml").write_bytes(b"\xff\xfe"), "not valid TOML"),
        (lambda root: (root / "brand.toml").unlink(), "missing"),
    ],
)
def test_a_damaged_brand_file_is_one_config_error(tmp_path, edit, says):
    root = _damage(tmp_path, edit)
    with pytest.raises(ConfigError) as info:
        load_assets(root)
    message = str(info.value)
    assert message.startswith("web_assets/brand.toml: ") and says in message
    assert "\n" not in message


def test_the_console_refuses_to_start_with_a_damaged_brand(tmp_path, monkeypatch):
    root = _damage(tmp_path, _sub("brand.toml", '"#0e7c86"', '"#0e7c8"'))
    monkeypatch.setattr(assets, "web_assets_root", lambda: root)
    with pytest.raises(ConfigError, match="primary_color"):
        ConsoleApp(None, port=free_port())  # type: ignore[arg-type]  # fails before it needs one


def test_the_brand_validates_itself():
    good = load_assets()
    fields = {k: getattr(good, k) for k in ConsoleAssets.__dataclass_fields__}
    with pytest.raises(ConfigError, match="primary_color"):
        ConsoleAssets(**{**fields, "primary_color": "#12345"})


def test_the_report_page_is_self_contained(tmp_path):
    run = tmp_path / "eval-x"
    run.mkdir()
    shutil.copy(ROOT / "web_assets" / "logo.svg", run / "plot.svg")
    (run / "report.md").write_text("# Report\n\n![plot](plot.svg)\n![gone](gone.png)\n")
    page = report_page(tmp_path)
    assert f"`{run / 'report.md'}`" in page and "](data:image/svg+xml;base64," in page
    assert "*(gone: image missing)*" in page and "gone.png)" not in page
    assert "\n### Report\n" in page  # headings two levels down, under the Help tab's own


def test_without_a_run_the_report_is_the_committed_one_or_says_how_to_make_one(tmp_path):
    page = report_page(tmp_path / "runs")
    committed = ROOT / "docs" / "eval" / "report.md"
    if committed.is_file():  # a source checkout (this repository)
        assert f"`{committed}`" in page and "Table I" in page
        assert "![" not in page or "](data:image/png;base64," in page
    else:
        assert "houston eval all --out" in page


# ---------------------------------------------------------------------- what the console serves
@pytest.fixture(scope="module")
def served(tmp_path_factory):
    world = SimWorld()
    session = HeadlessConsole(
        sim_rig(world),
        ConsoleConfig(method="open_loop", demos=tmp_path_factory.mktemp("demos")),
    )
    runs = tmp_path_factory.mktemp("runs")
    app = ConsoleApp(session, port=free_port(), review=ReviewSession(runs))
    client = RecordingClient(app.url)
    client.wait_for(lambda: client.has("Reload report"), "the Help tab")
    yield app, client, runs
    client.close()
    session.close()
    app.close()
    world.close()


def test_the_theme_carries_the_brand(served):
    app, client, _ = served
    brand = app.assets
    client.wait_for(lambda: client.of("ThemeConfigurationMessage"), "the theme")
    theme = client.of("ThemeConfigurationMessage")[-1]
    assert theme["show_share_button"] is False and theme["dark_mode"] is brand.dark_mode
    primary = theme["colors"][8]  # viser puts the brand colour at shade 8 of its palette
    rgb = tuple(int(primary[i : i + 2], 16) for i in (1, 3, 5))
    assert max(abs(a - b) for a, b in zip(rgb, brand.brand_rgb, strict=True)) <= 2, (primary, brand)
    image = theme["titlebar_content"]["image"]
    for key, name in (("image_url_light", "logo.svg"), ("image_url_dark", "logo_dark.svg")):
        svg = base64.b64decode(image[key].split(",", 1)[1])
        assert svg == (ROOT / "web_assets" / name).read_bytes()
    assert image["image_alt"] == brand.title
    client.wait_for(lambda: client.of("SetGuiPanelLabelMessage"), "the panel label")
    assert client.of("SetGuiPanelLabelMessage")[-1]["label"] == brand.title


def test_the_help_tab_shows_the_help_text(served):
    _, client, _ = served
    help_md = (ROOT / "web_assets" / "help.md").read_text()
    client.wait_for(lambda: help_md in client.markdown(), "the help text")
    groups = client.of("GuiTabGroupMessage")
    assert any("Help" in g["props"]["_tab_labels"] for g in groups)


def _shortcut_keys(help_md: str) -> set[str]:
    section = re.split(r"^#+ Keyboard shortcuts$", help_md, flags=re.MULTILINE)[1].split("\n#", 1)[0]
    return {m.lower() for m in re.findall(r"^\|\s*`([^`]+)`\s*\|", section, re.MULTILINE)}


def test_the_help_lists_exactly_the_shortcuts_the_console_binds(served):
    app, client, _ = served
    client.wait_for(lambda: client.of("RegisterCommandMessage"), "the commands")
    bound = {
        "+".join(filter(None, (c["props"]["modifier"], c["props"]["hotkey"]))).lower()
        for c in client.of("RegisterCommandMessage")
        if c["props"]["hotkey"] is not None
    }
    assert {"arrowleft", "arrowright", "arrowup", "arrowdown"} <= bound
    assert _shortcut_keys(app.assets.help_md) == bound


def test_the_help_names_every_tab_and_button(served):
    app, client, _ = served
    help_md = app.assets.help_md
    tabs = {label for g in client.of("GuiTabGroupMessage") for label in g["props"]["_tab_labels"]}
    assert {"Run", "Label", "Review", "Help"} <= tabs
    assert [t for t in sorted(tabs) if not re.search(rf"^#+ {t}$", help_md, re.MULTILINE)] == []
    kinds = ("GuiButtonMessage", "GuiButtonGroupMessage")
    buttons = {m["props"]["label"] for kind in kinds for m in client.of(kind)}
    assert [b for b in sorted(buttons) if f"**{b}**" not in help_md] == []


def test_the_report_page_is_served_and_reloaded(served):
    _, client, runs = served
    committed = ROOT / "docs" / "eval" / "report.md"
    if committed.is_file():
        client.wait_for_text(f"`{committed}`")
    run = runs / "eval-new"
    run.mkdir()
    (run / "report.md").write_text("# HOUSTON evaluation in simulation\n\nrun eval-new, 0 trials\n")
    client.click("Reload report")
    client.wait_for_text("run eval-new, 0 trials")
    assert any(f"`{run / 'report.md'}`" in m for m in client.markdown())


@pytest.mark.slow
def test_a_wheel_ships_the_web_assets_and_no_docs(tmp_path):
    source = tmp_path / "src"  # a copy, so that the build leaves the checkout alone
    ignore = shutil.ignore_patterns("__pycache__", "*_checkpoints")
    for name in ("core", "sim", "perception", "control", "server", "web_assets"):
        shutil.copytree(ROOT / name, source / name, ignore=ignore)
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, source / name)
    command = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q"]
    subprocess.run([*command, "-w", str(tmp_path), str(source)], check=True, capture_output=True, timeout=240)
    (wheel,) = tmp_path.glob("houston-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    assert {f"houston/web_assets/{name}" for name in FILES} <= names
    assert not any(n.startswith("docs/") or "/docs/" in n for n in names)

"""The key table and the shipped bridge configuration derived from it."""

import json
from importlib import resources

from houston.server.bus.bridge_config import SHIPPED_NAME, bridge_config
from houston.server.bus.cdr import typestore
from houston.server.bus.keys import ARM_KEYS, Direction, all_keys, key_table_markdown


def test_every_key_has_a_registered_type():
    types = typestore().types
    for name, key in all_keys():
        for typename in (key.msg_type, key.reply_type):
            if typename:
                assert typename in types, (name, typename)


def test_keys_are_unique_and_crtk_named():
    names = [name for name, _ in all_keys()]
    assert len(names) == len(set(names))
    assert {"PSM1/measured_js", "PSM2/move_cp", "PSM1/jaw/servo_jp", "stereo/left/image_raw"} <= set(names)
    assert all(not n.startswith("/") for n in names)
    commands = {k.name for k in ARM_KEYS if k.direction is Direction.TO_ROBOT}
    assert "{arm}/state_command" in commands


def test_shipped_bridge_config_matches_the_key_table():
    shipped = resources.files("houston.server.bus").joinpath("bridge", SHIPPED_NAME).read_text()
    assert shipped == bridge_config()
    body = json.loads("\n".join(line for line in shipped.splitlines() if not line.startswith("//")))
    allow = body["plugins"]["ros2dds"]["allow"]
    assert "/PSM1/measured_js" in allow["publishers"] and "/PSM2/servo_jp" in allow["subscribers"]
    assert body["scouting"]["multicast"]["enabled"] is False
    assert body["listen"]["endpoints"] == ["tcp/127.0.0.1:7447"]


def test_markdown_table_lists_every_entry():
    table = key_table_markdown()
    assert "`{arm}/measured_cp`" in table and "`sim/reset`" in table


def test_docs_carry_the_current_table():
    from pathlib import Path

    docs = Path(__file__).resolve().parents[3] / "docs" / "bus.md"
    assert key_table_markdown() in docs.read_text()

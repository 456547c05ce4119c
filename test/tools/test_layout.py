"""The shipped Foxglove layout reads what a recorded bag and the live view carry."""

from pathlib import Path

import pytest

from hysteresis_control.bag.msgtypes import message_type
from hysteresis_control.bag.reader import read_bag
from hysteresis_control.cli import main
from hysteresis_control.params import LIVE_VIEW_PARAMETERS
from hysteresis_control.topics import DIAGNOSTICS_TOPIC, topic_type
from hysteresis_control.view.layout import layout_path, load_layout, panel_ids, topic_references

CONFIG = Path(__file__).resolve().parents[2] / "config" / "example_7_1.yaml"
LIVE_ONLY = {DIAGNOSTICS_TOPIC}
"""Read by the layout but not recorded (the recorder takes the loop topics, not /diagnostics)."""


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    path = tmp_path_factory.mktemp("layout") / "run"
    assert main(["simulate", "--config", str(CONFIG), "--duration", "2",
                 "--bag", str(path), "--quiet"]) == 0
    return read_bag(path)


def fields(msgtype: str) -> set[str]:
    """Field names of a message type (its own definition, before the nested ones)."""
    own = message_type(msgtype).msgdef.split("\n====", 1)[0]
    return {line.split()[1] for line in own.splitlines() if line.strip() and "=" not in line}


def test_every_panel_is_placed_once():
    layout = load_layout()
    placed = list(panel_ids(layout["layout"]))
    assert sorted(placed) == sorted(layout["configById"])


def test_hysteresis_loops_are_xy_plots_of_v():
    xy = {(c["xAxisPath"]["value"], c["paths"][0]["value"])
          for c in load_layout()["configById"].values() if c.get("xAxisVal") == "custom"}
    assert xy == {("/u.data", "/v.data"), ("/w.data", "/v.data")}


def test_layout_reads_topics_and_fields_a_recorded_bag_has(bag):
    references = topic_references(load_layout())
    assert {"/reference", "/y", "/u", "/v", "/w", "/tracking_error", "/compensation_error",
            "/sliding_surface", "/modulation"} <= set(references)
    for topic, read in references.items():
        if topic in LIVE_ONLY:
            continue
        assert topic in bag.topics, f"{topic} is not in a recorded bag"
        msgtype = bag.topics[topic].msgtype
        assert msgtype == topic_type(topic), "the bag and the live view give it one type"
        assert read <= fields(msgtype), (topic, read)


def test_live_view_serves_every_topic_the_layout_reads():
    served = next(spec.default for spec in LIVE_VIEW_PARAMETERS if spec.name == "topics")
    assert set(topic_references(load_layout())) <= {"/" + t.lstrip("/") for t in served}


def test_view_prints_where_the_layout_is(capsys):
    assert main(["view", "--layout"]) == 0
    assert capsys.readouterr().out.strip() == str(layout_path().resolve())

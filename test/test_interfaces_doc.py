"""doc/interfaces.md is kept in step with the code: the topics it names are the topics the nodes use.

``contract()`` reads the document's topic tables (also used by test_rviz_config.py).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import pytest
from conftest import ROOT

DOC = ROOT / 'doc' / 'interfaces.md'
TOPIC = re.compile(r'`(/[a-z][a-z0-9_/]*)`')
CODE_TOPIC = re.compile(r"""['"](/[a-z][a-z0-9_]*(?:/[a-z0-9_]+)*)['"]""")
# ROS's own topics, which bag_record names only to leave them out.
ROS_OWN = {'/rosout', '/parameter_events'}
# In the document before the code: the TF and 3-D node work of issue 18 and the 3-D issues.
PENDING: set[str] = set()


@dataclass(frozen=True)
class TopicSpec:
    """One row of a topic table: message type and the QoS the publisher offers."""

    name: str
    msg_type: str
    reliable: bool
    transient_local: bool
    qos_text: str


def markdown_tables(text: str) -> list[tuple[list[str], list[list[str]]]]:
    """Every pipe table of ``text`` as (header cells, body rows of cells)."""
    out: list[tuple[list[str], list[list[str]]]] = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        if lines[i].startswith('|') and i + 1 < len(lines) and re.match(r'^\|\s*-{3}', lines[i + 1]):
            header = [c.strip() for c in lines[i].strip().strip('|').split('|')]
            rows = []
            i += 2
            while i < len(lines) and lines[i].startswith('|'):
                rows.append([c.strip() for c in lines[i].strip().strip('|').split('|')])
                i += 1
            out.append((header, rows))
        else:
            i += 1
    return out


def node_table_topics(text: str) -> dict[str, set[str]]:
    """Topic → executables that name it, from the node table(s)."""
    out: dict[str, set[str]] = {}
    for header, rows in markdown_tables(text):
        if header[:3] != ['executable', 'subscribes', 'publishes']:
            continue
        for row in rows:
            for cell in row[1:3]:
                for topic in TOPIC.findall(cell):
                    out.setdefault(topic, set()).add(row[0].strip('`'))
    return out


def contract(text: str | None = None) -> dict[str, TopicSpec]:
    """Topic → its type and QoS, from the topic tables of doc/interfaces.md."""
    text = DOC.read_text() if text is None else text
    out: dict[str, TopicSpec] = {}
    for header, rows in markdown_tables(text):
        if header[:3] != ['topic', 'type', 'QoS']:
            continue
        for row in rows:
            qos = row[2].lower()
            if not re.fullmatch(r'[a-z0-9_]+/[A-Za-z0-9]+', row[1]):
                continue  # a row that refers back ("as above") rather than defining a topic
            for topic in TOPIC.findall(row[0]):
                out[topic] = TopicSpec(topic, row[1], reliable='best effort' not in qos,
                                       transient_local='transient local' in qos, qos_text=row[2])
    return out


def code_text() -> str:
    return '\n'.join(p.read_text() for p in sorted(ROOT.glob('uv_*/**/*.py')))


NODE_TOPICS = node_table_topics(DOC.read_text())


def _marks(topic: str):
    if topic in PENDING:
        return [pytest.mark.xfail(reason='in the contract before the code (TF / 3-D work)', strict=False)]
    return []


@pytest.mark.parametrize('topic', [pytest.param(t, marks=_marks(t)) for t in sorted(NODE_TOPICS)])
def test_every_topic_of_the_node_tables_is_in_the_code(topic):
    assert re.search(rf"""['"]{re.escape(topic)}['"]""", code_text()), f'{topic} is in no uv_* source'


def test_every_topic_the_code_names_is_in_the_document():
    named = set(CODE_TOPIC.findall(code_text())) - ROS_OWN
    assert named, 'found no topic names in the code'
    assert named <= set(contract()), sorted(named - set(contract()))


def test_node_tables_and_topic_tables_name_the_same_topics():
    assert set(NODE_TOPICS) == set(contract())


def test_the_contract_is_read_as_written():
    c = contract()
    assert c['/odom'] == TopicSpec('/odom', 'nav_msgs/Odometry', True, False, 'reliable, depth 10')
    assert not c['/scan'].reliable and not c['/scan'].transient_local
    assert c['/tf_static'].msg_type == 'tf2_msgs/TFMessage' and c['/tf_static'].transient_local
    assert {t for t, s in c.items() if s.transient_local} == {
        '/map', '/costmap', '/plan', '/scene/markers', '/tf_static', '/voxel_map', '/mapper/integrated',
        '/speed_limit'}
    assert {t for t, s in c.items() if not s.reliable} == {'/scan', '/sonar/points', '/altitude'}
    assert NODE_TOPICS['/odom'] == {'vehicle_sim', 'mapper', 'planner', 'regulator'}


def test_the_document_stands_alone():
    text = DOC.read_text()
    assert '../shared' not in text and 'shared/' not in text
    for frame in ('map', 'base_link', 'radar_link', 'sonar_link'):
        assert f'`{frame}`' in text

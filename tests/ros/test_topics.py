"""flexjoint_ros.topics: one list of what is recorded, for the nodes, the scripts and the benchmark."""

from __future__ import annotations

import importlib
import subprocess
import sys

import yaml

from flexjoint_ros import topics


def test_every_topic_has_a_message_type_that_loads():
    for name, type_name in topics.TYPES.items():
        package, kind, class_name = type_name.split("/")
        msg = getattr(importlib.import_module(f"{package}.{kind}"), class_name)
        assert msg.__class__.__name__ == f"Metaclass_{class_name}", name  # a generated ROS message
    recorded = set(topics.RECORDED)
    assert set(topics.PER_SAMPLE) < recorded and set(topics.CONTROLLER_SIDE) < recorded
    assert set(topics.RECORDED) - set(topics.PER_SAMPLE) == {topics.TRAJECTORY, topics.DIAGNOSTICS}


def test_the_recorder_parameter_is_a_yaml_list_of_name_and_type():
    value = yaml.safe_load(topics.recorder_topics_param())
    assert value == [f"{name}:{topics.TYPES[name]}" for name in topics.RECORDED]


def test_the_command_line_prints_the_sets_the_scripts_read():
    def run(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "flexjoint_ros.topics", *args], capture_output=True,
                              text=True, timeout=60)

    assert run("per-sample").stdout.split() == list(topics.PER_SAMPLE)
    assert run("controller-side").stdout.split() == list(topics.CONTROLLER_SIDE)
    assert run("recorded").stdout.split() == list(topics.RECORDED)
    assert run("recorder-param").stdout.strip() == topics.recorder_topics_param()
    bad = run("everything")
    assert bad.returncode == 2 and "invalid choice: 'everything'" in bad.stderr

"""ROS domain leases (flexjoint_bag.ros_domain): never two holders of one id, across processes too."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from flexjoint_bag import ros_domain


@pytest.fixture
def lock_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("FLEXJOINT_DOMAIN_LOCK_DIR", str(tmp_path))
    return tmp_path


def test_leases_in_one_process_are_disjoint_and_in_range(lock_dir):
    a = ros_domain.lease_domains(3)
    b = ros_domain.lease_domains(2)
    assert len(set(a.ids) | set(b.ids)) == 5
    assert all(1 <= i <= 101 for i in a.ids + b.ids)
    a.release()
    b.release()


def test_lease_held_by_another_process_is_not_taken_and_freed_when_it_dies(lock_dir):
    holder = subprocess.Popen(
        [sys.executable, "-c",
         "import sys, time; from flexjoint_bag import ros_domain as r; l = r.lease_domains(1); "
         "print(l.id, flush=True); time.sleep(60)"],
        stdout=subprocess.PIPE, text=True, env={**os.environ, "FLEXJOINT_DOMAIN_LOCK_DIR": str(lock_dir)},
    )
    try:
        held = int(holder.stdout.readline())
        mine = ros_domain.lease_domains(101 - 1)  # every other id
        assert held not in mine.ids
        with pytest.raises(RuntimeError, match="no 1 free ROS domain"):
            ros_domain.lease_domains(1, timeout_s=0.3)
        mine.release()
    finally:
        holder.kill()  # SIGKILL: the kernel releases its flock
        holder.wait()
    again = ros_domain.lease_domains(1, timeout_s=5.0)
    assert 1 <= again.id <= 101
    again.release()


def test_released_id_cools_down_while_others_are_free(lock_dir):
    first = ros_domain.lease_domains(1)
    released = first.id
    first.release()
    taken = [ros_domain.lease_domains(1) for _ in range(20)]
    assert released not in [t.id for t in taken]
    for t in taken:
        t.release()


def test_bad_count_refused(lock_dir):
    with pytest.raises(ValueError, match="count"):
        ros_domain.lease_domains(0)

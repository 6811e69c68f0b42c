"""The SQLite job store: the queue length it keeps in memory agrees with the table through
every status change, and a reopened store counts the table again."""

from __future__ import annotations

import sqlite3

from server.store import JobStore


def _table_count(path, status: str) -> int:
    with sqlite3.connect(path) as db:
        return db.execute("SELECT COUNT(*) FROM jobs WHERE status = ?", (status,)).fetchone()[0]


def test_queue_length_follows_every_status_change(tmp_path):
    path = tmp_path / "jobs.sqlite"
    store = JobStore(path)
    ids = [store.create({"n": i}, title=f"job {i}", preset=None, duration_s=1.0)["id"] for i in range(5)]
    assert store.count("queued") == _table_count(path, "queued") == 5
    assert store.mark_running(ids[0])
    assert not store.mark_running(ids[0])          # no longer queued: no second decrement
    assert store.cancel_queued(ids[1])
    assert not store.cancel_queued(ids[0])         # running, not queued
    assert store.count("queued") == _table_count(path, "queued") == 3
    assert store.count("running") == 1
    store.finish(ids[0], "succeeded")
    assert store.count("queued") == 3
    assert store.mark_running(ids[2])
    store.close()

    # A restart: the running job is interrupted and re-queued (the restart rule), and the
    # new store's count comes from the table.
    store = JobStore(path)
    assert store.count("queued") == 2
    assert store.recover() == [ids[2]]
    assert store.count("queued") == _table_count(path, "queued") == 3
    store.close()


def test_sequence_numbers_increase_in_submission_order(tmp_path):
    store = JobStore(tmp_path / "jobs.sqlite")
    rows = [store.create({}, title="", preset=None, duration_s=1.0) for _ in range(3)]
    assert [r["seq"] for r in rows] == [1, 2, 3]
    store.close()

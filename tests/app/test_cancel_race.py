"""Cancelling a job that a server claims between the API's read and its update, on a real
SQLite file: the cancel wins (it used to answer ``running`` and cancel nothing, CI stop 23)."""

from __future__ import annotations

import uuid

import pytest

from app.db import make_engine, make_sessionmaker, migrate, session_scope, utcnow
from app.errors import JobStateError
from app.jobs import queue, service
from app.jobs.models import Job
from app.jobs.schemas import JobStatus


@pytest.fixture
def sessions(tmp_path):
    engine = make_engine(f"sqlite:///{tmp_path / 'race.db'}")
    migrate(engine)
    yield make_sessionmaker(engine)
    engine.dispose()


def _queued(sessions) -> str:
    job_id = str(uuid.uuid4())
    with session_scope(sessions) as s:
        s.add(Job(id=job_id, kind="prediction", status="queued", request={}, payload={},
                  attempts=0, expected_steps=10, created_at=utcnow()))  # fmt: skip
    return job_id


def _status(sessions, job_id: str) -> str:
    with sessions() as s:
        job = s.get(Job, job_id)
        assert job is not None
        return job.status


def test_a_job_claimed_after_the_cancel_read_it_is_still_cancelled(sessions):
    job_id = _queued(sessions)
    with sessions() as api:
        read = api.get(Job, job_id)  # the cancel's read (held: the session keeps it loaded)
        assert read is not None and read.status == "queued"
        assert queue.claim_next(sessions, sec_per_step=1e-6, owner="server-b") is not None
        job = service.cancel_job(session=api, job_id=job_id)  # reads the same loaded row
        api.commit()
    assert job.status is JobStatus.cancelled
    assert _status(sessions, job_id) == "cancelled"


def test_a_job_that_ended_after_the_cancel_read_it_keeps_its_status(sessions):
    job_id = _queued(sessions)
    with sessions() as api:
        read = api.get(Job, job_id)
        assert read is not None
        queue.claim_next(sessions, sec_per_step=1e-6, owner="server-b")
        assert queue.cancel_running(sessions, job_id)  # ended elsewhere meanwhile
        with pytest.raises(JobStateError, match="already cancelled"):
            service.cancel_job(session=api, job_id=job_id)
        api.rollback()
    assert _status(sessions, job_id) == "cancelled"

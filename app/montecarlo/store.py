"""The Monte-Carlo runner's database work: stored ranges, chunks, progress, the end of a job.

Each function is one transaction; the runner calls them in a thread (``asyncio.to_thread``).
"""

from __future__ import annotations

from typing import Any

from sqlalchemy import func, select, update
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session, sessionmaker

from app.db import session_scope, utcnow
from app.jobs.models import Job
from app.jobs.schemas import JobStatus
from app.montecarlo.models import McChunk

__all__ = ["finish", "job_status", "store_chunk", "stored_ranges", "update_progress"]


def stored_ranges(sessions: sessionmaker[Session], job_id: str) -> list[tuple[int, int]]:
    """Run ranges ``(start, stop)`` already stored for the job (a resumed job skips them)."""
    with session_scope(sessions) as s:
        rows = s.execute(select(McChunk.start, McChunk.stop).where(McChunk.job_id == job_id)
                         .order_by(McChunk.start)).all()  # fmt: skip
        return [(int(a), int(b)) for a, b in rows]


def job_status(sessions: sessionmaker[Session], job_id: str) -> str | None:
    """The job's status now (None if it was deleted)."""
    with session_scope(sessions) as s:
        return s.scalar(select(Job.status).where(Job.id == job_id))


def store_chunk(sessions: sessionmaker[Session], job_id: str, out: dict[str, Any]) -> bool:
    """Store a flown chunk, whole or not at all; False if that range is already stored or the
    job is no longer running.

    A cancelled job keeps the chunks stored before its cancel as its partial results, and
    nothing after it: a chunk that ended on its worker just before the cancel but reaches the
    runner after it is dropped, so a cancelled job's runs no longer change once it says
    ``cancelled``.
    """
    try:
        with session_scope(sessions) as s:
            status = s.scalar(select(Job.status).where(Job.id == job_id))
            if status != JobStatus.running:
                return False
            s.add(McChunk(job_id=job_id, start=out["start"], stop=out["stop"],
                          columns=out["columns"], runs=out["runs"],
                          band_points=out["band_points"], bands=out["bands"],
                          run_time_s=out["run_time_s"], pid=out.get("pid"),
                          created_at=utcnow()))  # fmt: skip
    except IntegrityError:
        return False
    return True


def update_progress(sessions: sessionmaker[Session], job_id: str, fraction: float) -> None:
    """Re-estimate the job's run time from the share of runs done, so that the job's
    ``progress_pct`` (elapsed / expected) reads that share now and moves on from it."""
    with session_scope(sessions) as s:
        job = s.get(Job, job_id)
        if job is None or job.status != JobStatus.running or job.started_at is None:
            return
        started = job.started_at if job.started_at.tzinfo else job.started_at.replace(
            tzinfo=utcnow().tzinfo)  # fmt: skip
        elapsed = max((utcnow() - started).total_seconds(), 1e-3)
        s.execute(update(Job).where(Job.id == job_id, Job.status == JobStatus.running)
                  .values(expected_run_s=elapsed / max(fraction, 1e-6)))  # fmt: skip


def finish(sessions: sessionmaker[Session], job_id: str) -> bool:
    """Mark a running job succeeded (its results are the stored chunks); its run time is the
    chunks' engine time."""
    with session_scope(sessions) as s:
        run_time_s = float(s.scalar(select(func.sum(McChunk.run_time_s))
                                    .where(McChunk.job_id == job_id)) or 0.0)  # fmt: skip
        res = s.execute(update(Job).where(Job.id == job_id, Job.status == JobStatus.running)
                        .values(status=JobStatus.succeeded, finished_at=utcnow(),
                                run_time_s=run_time_s, error=None))  # fmt: skip
        return bool(res.rowcount == 1)  # type: ignore[attr-defined]

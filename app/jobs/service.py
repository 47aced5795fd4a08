"""Job use cases: read, list, cancel, and the stored time series."""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Callable, Iterator
from datetime import datetime
from typing import Any

from sqlalchemy import func, select, update
from sqlalchemy.orm import Session

from app.db import utcnow
from app.errors import JobNotFoundError, JobStateError, Problem
from app.jobs.codec import decode_series
from app.jobs.models import Job, JobResult
from app.jobs.schemas import (
    TERMINAL,
    JobPublic,
    JobResultPublic,
    JobsPublic,
    JobStatus,
    ManoeuvresPublic,
    Summary,
)

__all__ = ["LiveTime", "cancel_job", "count_by_state", "get_job", "iter_series_csv",
           "job_public", "list_jobs", "nominal_duration_s", "series_rows"]  # fmt: skip

#: Simulated time (s) a running job has reached, by job id (``Dispatcher.simulated_s``).
LiveTime = Callable[[str], float | None]


def _aware(t: datetime | None) -> datetime | None:
    from datetime import UTC

    # PostgreSQL returns aware times (kept as they are), SQLite naive ones (in UTC).
    return None if t is None else t if t.tzinfo is not None else t.replace(tzinfo=UTC)


def nominal_duration_s(job: Job) -> float | None:
    """The flight time the job is expected to simulate (s): ``payload["nominal_duration_s"]``,
    else expected steps times the step."""
    payload = job.payload or {}
    nominal = payload.get("nominal_duration_s")
    if nominal is None:
        dt_s = (payload.get("options") or {}).get("dt_s")
        nominal = job.expected_steps * dt_s if dt_s else None
    return float(nominal) if nominal else None


def _progress(job: Job, simulated_s: float | None) -> float | None:
    status = JobStatus(job.status)
    if status is JobStatus.succeeded:
        return 100.0
    if status is JobStatus.queued:
        return 0.0
    if status is not JobStatus.running:
        return None
    nominal_s = nominal_duration_s(job)
    if simulated_s is not None and nominal_s:
        # Wind and turns make a flight longer than nominal: hold at 99 until it is stored.
        return round(min(99.0, 100.0 * simulated_s / nominal_s), 1)
    # An executor that cannot report: an estimate from elapsed and expected run time.
    started = _aware(job.started_at)
    if started is None or not job.expected_run_s:
        return 0.0
    elapsed = (utcnow() - started).total_seconds()
    return round(min(99.0, 100.0 * elapsed / job.expected_run_s), 1)


def _warnings(job: Job) -> list[str]:
    source = job.request.get("file") if isinstance(job.request, dict) else None
    return list(source.get("warnings") or []) if isinstance(source, dict) else []


def job_public(job: Job, result: JobResult | None = None, *,
               live: LiveTime | None = None) -> JobPublic:  # fmt: skip
    """The API view of a job (``result`` is needed for its sample count; ``live`` for the
    progress of a running one)."""
    simulated_s = live(job.id) if live is not None and job.status == JobStatus.running else None
    url = f"/v1/jobs/{job.id}"
    res = None
    # Only simulations have a flight summary (a flight-log parse job's is the log's digest).
    if job.status == JobStatus.succeeded and job.summary is not None and "outcome" in job.summary:
        summary = dict(job.summary)
        manoeuvres = summary.pop("manoeuvres", None)
        checked = Summary.model_validate(summary)
        res = JobResultPublic(
            summary=checked, feasibility=checked.feasibility,
            manoeuvres=None if manoeuvres is None else ManoeuvresPublic.model_validate(manoeuvres),
            columns=result.columns if result else [],
            n_samples=result.n_rows if result else 0,
            series_url=f"{url}/series",
            series_csv_url=f"{url}/series?format=csv",
        )
    return JobPublic(
        id=job.id, kind=job.kind, status=JobStatus(job.status), label=job.label,
        vehicle_id=job.vehicle_id, progress_pct=_progress(job, simulated_s),
        simulated_time_s=simulated_s, attempts=job.attempts,
        created_at=_aware(job.created_at) or job.created_at, started_at=_aware(job.started_at),
        finished_at=_aware(job.finished_at), run_time_s=job.run_time_s,
        expected_steps=job.expected_steps, request=job.request, warnings=_warnings(job),
        error=Problem.model_validate(job.error) if job.error else None, result=res, url=url,
    )  # fmt: skip


def _row(session: Session, job_id: str) -> Job:
    job = session.get(Job, job_id)
    if job is None:
        raise JobNotFoundError(f"No job with id {job_id!r}.")
    return job


def get_job(*, session: Session, job_id: str, live: LiveTime | None = None) -> JobPublic:
    """One job."""
    job = _row(session, job_id)
    return job_public(job, session.get(JobResult, job_id), live=live)


def list_jobs(*, session: Session, status: list[JobStatus] | None, vehicle_id: str | None,
              label: str | None, created_after: datetime | None,
              created_before: datetime | None, limit: int, offset: int,
              live: LiveTime | None = None) -> JobsPublic:  # fmt: skip
    """A page of jobs, newest first, filtered."""
    q = select(Job)
    if status:
        q = q.where(Job.status.in_([s.value for s in status]))
    if vehicle_id:
        q = q.where(Job.vehicle_id == vehicle_id)
    if label:
        q = q.where(Job.label == label)
    if created_after:
        q = q.where(Job.created_at >= created_after)
    if created_before:
        q = q.where(Job.created_at < created_before)
    total = session.scalar(select(func.count()).select_from(q.subquery())) or 0
    rows = session.scalars(q.order_by(Job.created_at.desc(), Job.id.desc())
                           .limit(limit).offset(offset)).all()  # fmt: skip
    results = {r.job_id: r for r in session.scalars(
        select(JobResult).where(JobResult.job_id.in_([j.id for j in rows])))}  # fmt: skip
    items = [job_public(j, results.get(j.id), live=live) for j in rows]
    return JobsPublic(items=items, total=total, limit=limit, offset=offset)


def cancel_job(*, session: Session, job_id: str) -> JobPublic:
    """Cancel a queued or running job (a running one's result will be dropped)."""
    job = _row(session, job_id)
    # Whatever the status is now, not the one read above: a server may have claimed the
    # queued job (now running) in between, and that cancel must not be lost.
    res = session.execute(update(Job).where(Job.id == job_id, Job.status.not_in(TERMINAL))
                          .values(status=JobStatus.cancelled, finished_at=utcnow()))  # fmt: skip
    session.refresh(job)
    if res.rowcount != 1:  # type: ignore[attr-defined]
        raise JobStateError(f"The job is already {job.status}.")
    return job_public(job)


def count_by_state(*, session: Session) -> dict[str, int]:
    """Number of jobs in each state (every state listed)."""
    counts = {s.value: 0 for s in JobStatus}
    for status, n in session.execute(select(Job.status, func.count()).group_by(Job.status)):
        counts[status] = int(n)
    return counts


def _result(session: Session, job_id: str) -> JobResult:
    job = _row(session, job_id)
    if job.status != JobStatus.succeeded:
        raise JobStateError(f"The job is {job.status}; a series exists once it succeeded.")
    result = session.get(JobResult, job_id)
    if result is None:  # stored with the status; gone after MISSION_ENERGY_SERIES_RETENTION_DAYS
        raise JobStateError("The job's series is no longer stored (deleted by the retention "
                            "cleanup); its summary remains.")  # fmt: skip
    return result


def _clean(row: list[float]) -> list[float | None]:
    return [v if math.isfinite(v) else None for v in row]


def series_rows(*, session: Session, job_id: str, every: int = 1) -> tuple[list[str], list[Any]]:
    """Columns and rows (every ``every``-th sample) of a succeeded job."""
    res = _result(session, job_id)
    data = decode_series(res.series, len(res.columns))[::every]
    return res.columns, [_clean(r) for r in data.tolist()]


def iter_series_csv(*, session: Session, job_id: str, every: int = 1) -> Iterator[str]:
    """The series as CSV text, a header then chunks of rows."""
    res = _result(session, job_id)
    data = decode_series(res.series, len(res.columns))[::every]
    columns = list(res.columns)

    def chunks() -> Iterator[str]:
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(columns)
        for i, row in enumerate(data.tolist()):
            writer.writerow([repr(v) for v in row])
            if i % 2000 == 1999:
                yield buf.getvalue()
                buf.seek(0)
                buf.truncate()
        yield buf.getvalue()

    return chunks()

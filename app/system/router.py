"""Operational endpoints: health, readiness, Prometheus metrics."""

from __future__ import annotations

from typing import Literal

from fastapi import APIRouter, Request
from fastapi.responses import PlainTextResponse
from pydantic import BaseModel, Field
from sqlalchemy import text

from app.deps import SessionDep
from app.errors import PROBLEM_JSON, NotReadyError, Problem
from app.jobs.service import count_by_state

__all__ = ["router"]

router = APIRouter(tags=["system"])


class HealthPublic(BaseModel):
    """Liveness or readiness."""

    status: str
    workers: int | None = Field(default=None, description="Worker processes of the executor.")
    workers_ready: bool | None = None
    executor: str | None = Field(default=None, description="Where jobs run: process or dask.")
    threads: int | None = Field(default=None, description="Jobs the workers can run at once.")


class NotReadyProblem(Problem):
    """``/ready``'s 503: a problem+json with what the service is waiting for."""

    state: Literal["warming_up", "unavailable"] = Field(
        default="unavailable",
        description="warming_up: the workers are starting (the first start compiles the "
        "kernels, tens of seconds; later ones load them in seconds), the detail says which; "
        "unavailable: something is wrong (database, dispatcher, executor), the detail says what.",
    )
    phase: Literal["starting_workers", "compiling_kernels", "loading_kernels"] | None = Field(
        default=None, description="While warming up: what the workers are doing."
    )


@router.get("/health", response_model=HealthPublic)
async def health() -> HealthPublic:
    """The process answers (liveness); on the event loop itself, so it waits for no thread."""
    return HealthPublic(status="ok")


@router.get(
    "/ready",
    response_model=HealthPublic,
    responses={503: {"model": NotReadyProblem, "content": {PROBLEM_JSON: {}},
                     "description": "Not ready: warming up (``phase``) or unavailable."}},
)
def ready(request: Request, session: SessionDep) -> HealthPublic:
    """The database answers, the dispatcher runs and the workers are warm (readiness).

    503 while not: ``state`` ``warming_up`` with ``phase`` and a detail such as ``workers
    warming up: compiling kernels in 2 processes (first start; about 40 s)``, or
    ``unavailable``.
    """
    session.execute(text("SELECT 1"))
    dispatcher = getattr(request.app.state, "dispatcher", None)
    if dispatcher is None or not dispatcher.running:
        raise NotReadyError("The job dispatcher is not running.", state="unavailable")
    executor = dispatcher.executor
    if not executor.ready:
        phase = executor.phase
        if phase is not None:
            detail = executor.phase_detail or phase.replace("_", " ")
            raise NotReadyError(f"workers warming up: {detail}", state="warming_up", phase=phase)
        raise NotReadyError(executor.problem or "The worker processes are not ready.",
                            state="unavailable")  # fmt: skip
    return HealthPublic(status="ready", workers=executor.workers, workers_ready=True,
                        executor=executor.kind, threads=executor.threads)  # fmt: skip


@router.get("/metrics", response_class=PlainTextResponse)
def metrics(request: Request, session: SessionDep) -> PlainTextResponse:
    """Prometheus metrics: jobs by state, queue depth, run times, dispatcher events."""
    counts = count_by_state(session=session)
    dispatcher = getattr(request.app.state, "dispatcher", None)
    executor = dispatcher.executor if dispatcher is not None else None
    body = request.app.state.metrics.render(
        jobs_by_state=counts,
        queue_depth=counts.get("queued", 0),
        workers=executor.workers if executor else 0,
        workers_ready=bool(executor and executor.ready),
        executor=executor.kind if executor else "none",
        threads=executor.threads if executor else 0,
    )
    return PlainTextResponse(body, media_type="text/plain; version=0.0.4")

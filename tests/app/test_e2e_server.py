"""End to end: uvicorn in a subprocess on a free port, driven by the project's client."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from app.cli import main as cli_main
from app.client import Client
from engine.api import FAST_OPTIONS, simulate
from engine.presets import M690A
from engine.reference import REFERENCE_MISSIONS

pytestmark = pytest.mark.slow


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Server:
    """``mission-energy serve`` as a subprocess in its own process group."""

    def __init__(self, data_dir: Path) -> None:
        self.port = _free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        env = dict(os.environ, MISSION_ENERGY_DISPATCH_POLL_S="0.05")
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "app.cli", "serve", "--port", str(self.port), "--workers",
             "1", "--data-dir", str(data_dir), "--log-level", "warning"],
            env=env, start_new_session=True,
        )  # fmt: skip

    def wait_ready(self, timeout_s: float = 120.0) -> None:
        deadline = time.monotonic() + timeout_s
        with Client(self.url, timeout_s=5.0) as api:
            while time.monotonic() < deadline:
                assert self.proc.poll() is None, "server exited"
                try:
                    if api.ready()["status"] == "ready":
                        return
                except Exception:
                    time.sleep(0.1)
        raise AssertionError("server not ready")

    def kill(self) -> None:
        """SIGKILL the server and its workers (a crash, no shutdown code runs)."""
        os.killpg(self.proc.pid, signal.SIGKILL)
        self.proc.wait(timeout=10)

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.kill()


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("server")


def test_long_mission_through_http_equals_engine(data_dir, capsys):
    server = Server(data_dir)
    try:
        server.wait_ready()
        with Client(server.url) as api:
            body = {"mission": {"type": "reference", "name": "long-survey"},
                    "options": {"dt_s": FAST_OPTIONS.dt_s}}  # fmt: skip
            job = api.wait_for_job(api.predict(body).id, timeout_s=120)
            assert job.status == "succeeded", job.error
            csv_text = api.series_csv(job.id, every=100)
        argv = ["predict", "--reference", "short-triangle", "--fast", "--format", "json"]
        capsys.readouterr()
        assert cli_main([*argv, "--server", server.url]) == 0
        remote = json.loads(capsys.readouterr().out)
        assert cli_main(argv) == 0
        local = json.loads(capsys.readouterr().out)
    finally:
        server.stop()
    assert server.proc.returncode in (0, -signal.SIGTERM)  # uvicorn re-raises SIGTERM
    ref = REFERENCE_MISSIONS["long-survey"]
    expected = simulate(ref.mission, M690A, ref.wind, FAST_OPTIONS)
    assert job.result is not None
    summary = job.result.summary
    assert summary.energy_j == expected.energy_j
    assert summary.flight_time_s == expected.flight_time_s
    assert summary.min_voltage_v == expected.min_voltage_v
    assert summary.max_current_a == expected.max_current_a
    assert summary.outcome == expected.outcome
    assert job.result.n_samples == expected.series.shape[0]
    assert remote["job_id"] and local["job_id"] is None
    assert remote["summary"]["energy_j"] == local["summary"]["energy_j"]
    lines = csv_text.splitlines()
    assert len(lines) == 1 + len(range(0, expected.series.shape[0], 100))
    assert float(lines[-1].split(",")[0]) == expected.series[::100][-1, 0]


def test_server_killed_mid_run_restarts_and_every_job_finishes(data_dir):
    body = {"mission": {"type": "reference", "name": "long-survey"}, "options": {"dt_s": 0.002}}
    server = Server(data_dir)
    try:
        server.wait_ready()
        with Client(server.url) as api:
            ids = [api.predict(body, wait=False).id for _ in range(3)]
            deadline = time.monotonic() + 60
            while api.get_job(ids[0]).status != "running":
                assert time.monotonic() < deadline
                time.sleep(0.02)
        server.kill()
        server = Server(data_dir)
        server.wait_ready()
        with Client(server.url) as api:
            jobs = [api.wait_for_job(i, timeout_s=120) for i in ids]
    finally:
        server.stop()
    assert [str(j.status) for j in jobs] == ["succeeded"] * 3
    assert jobs[0].attempts == 2
    assert len({j.result.summary.energy_j for j in jobs if j.result}) == 1

"""The committed OpenAPI document is the one the app serves."""

from __future__ import annotations

import json

from app.openapi import DEFAULT_PATH, main, openapi_document, render


def test_committed_openapi_matches_app():
    committed = DEFAULT_PATH.read_text(encoding="utf-8")
    served = render(openapi_document())
    assert json.loads(committed) == json.loads(served), "run: python -m app.openapi"
    assert committed == served


def test_openapi_check_flags_a_stale_file(tmp_path):
    stale = tmp_path / "openapi.json"
    stale.write_text("{}\n", encoding="utf-8")
    assert main(["--check", "--output", str(stale)]) == 1
    assert main(["--output", str(stale)]) == 0
    assert main(["--check", "--output", str(stale)]) == 0


def test_openapi_documents_the_api():
    doc = openapi_document()
    paths = doc["paths"]
    for path in ("/health", "/ready", "/metrics", "/v1/vehicles", "/v1/vehicles/{vehicle_id}",
                 "/v1/predictions", "/v1/jobs", "/v1/jobs/{job_id}", "/v1/jobs/{job_id}/cancel",
                 "/v1/jobs/{job_id}/series"):  # fmt: skip
        assert path in paths
    post = paths["/v1/predictions"]["post"]
    assert {"200", "202", "422", "429"} <= set(post["responses"])
    assert "application/problem+json" in post["responses"]["422"]["content"]

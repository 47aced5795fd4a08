"""The pages' one poller (``Poller`` in app/web/common.js) in Chromium against the real server:
it hands each answer to ``show`` while ``show`` says true, retries a failed request more
slowly, and stops when told (no request after ``stop``)."""

from __future__ import annotations

import pytest

from tests.app.browser import browser, open_page, server, skip_without_chromium

pytestmark = pytest.mark.slow

skip_without_chromium()

__all__ = ["browser", "server"]

#: Poll a URL with a Poller of `ms` and return what it saw after `wait` ms.
RUN = """async ({ url, ms, stopAfter, wait, first }) => {
  const { Poller } = await import("/web/common.js");
  const seen = { shown: [], ended: 0 };
  const poller = new Poller(ms, () => { seen.ended += 1; });
  poller.start("x", url, (body) => {
    seen.shown.push(Array.isArray(body) ? "list" : body.status ?? body.title ?? "?");
    return seen.shown.length < stopAfter;
  }, first ?? undefined);
  seen.idWhile = poller.id;
  await new Promise((r) => setTimeout(r, wait));
  seen.idAfter = poller.id;
  poller.stop();
  return seen;
}"""


def _requests_to(pg, path):
    hits: list[str] = []
    pg.on("request", lambda r: hits.append(r.url) if r.url.endswith(path) else None)
    return hits


def test_shows_each_answer_until_show_says_false(browser, server):
    with open_page(browser, server, "/") as pg:
        hits = _requests_to(pg, "/v1/reference-missions")
        seen = pg.evaluate(RUN, {"url": "/v1/reference-missions", "ms": 50, "stopAfter": 3,
                                 "wait": 1500, "first": None})
    assert seen["shown"] == ["list", "list", "list"]  # three answers, then no more polls
    assert len(hits) == 3
    assert seen["ended"] == 1  # onEnd once, when show said false; stop() after it is a no-op
    assert seen["idWhile"] == "x" and seen["idAfter"] is None


def test_a_body_in_hand_is_shown_first(browser, server):
    with open_page(browser, server, "/") as pg:
        hits = _requests_to(pg, "/v1/reference-missions")
        seen = pg.evaluate(RUN, {"url": "/v1/reference-missions", "ms": 50, "stopAfter": 2,
                                 "wait": 1000, "first": {"status": "queued"}})
    assert seen["shown"] == ["queued", "list"]
    assert len(hits) == 1


def test_a_failing_request_is_retried_more_slowly_until_stopped(browser, server):
    path = "/v1/jobs/00000000-0000-0000-0000-000000000000"
    with open_page(browser, server, "/", own_statuses=(404,)) as pg:
        hits = _requests_to(pg, path)
        seen = pg.evaluate(RUN, {"url": path, "ms": 100, "stopAfter": 99, "wait": 2100,
                                 "first": None})
        after_stop = len(hits)
        pg.wait_for_timeout(1000)
    assert seen["shown"] == []  # a 404 is not an answer to show
    # At once, then every 4 x 100 ms: 6 requests in 2.1 s (21 at the normal interval).
    assert 4 <= after_stop <= 7, after_stop
    assert len(hits) == after_stop  # nothing after stop()
    assert seen["ended"] == 1 and seen["idAfter"] == "x"

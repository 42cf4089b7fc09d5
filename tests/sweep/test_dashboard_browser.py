"""The Dask dashboard of a local cluster, with the [cluster] extra (bokeh), opened in headless
Chromium: its status page is drawn by Bokeh (canvases in the page), not "Dask needs bokeh"."""
from __future__ import annotations

import pytest

from tests.helpers.headless import evaluate_when, needs_chromium

distributed = pytest.importorskip("distributed")
pytest.importorskip("bokeh", reason="the dashboard needs the [cluster] extra's bokeh")

#: what the page shows: its text, and the canvases Bokeh drew (inside its shadow roots)
PAGE = """(() => {
  let canvases = 0, drawn = 0;
  const walk = root => root.querySelectorAll('*').forEach(el => {
    if (el.tagName === 'CANVAS') {
      canvases++;
      if (el.width > 0 && el.height > 0) drawn++;
    }
    if (el.shadowRoot) walk(el.shadowRoot);
  });
  walk(document);
  return {text: document.body ? document.body.innerText : '', canvases: canvases, drawn: drawn,
          title: document.title};
})()"""


@needs_chromium
def test_the_dashboard_status_page_renders():
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address="127.0.0.1:0", silence_logs=50) as cluster, \
            Client(cluster) as client:
        assert client.submit(sum, [1, 2, 3]).result() == 6   # a task for the page to show
        url = cluster.dashboard_link
        assert url.endswith("/status")
        page = evaluate_when(url, PAGE, lambda v: bool(v) and v["drawn"] >= 3, timeout_s=90)
    assert "Dask needs bokeh" not in page["text"]
    assert page["title"] == "Dask: Status"
    assert page["drawn"] >= 3, page   # the status page's plots: memory, processing, task stream, ...

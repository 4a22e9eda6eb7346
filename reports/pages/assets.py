"""plotly.js and the report's figures, embedded once per page, compressed.

plotly.js alone is 4.8 MB, more than the page may weigh (docs/reports.md: at most 4 MB for the
default matrix).  So the page carries it once, gzip-compressed and base64-encoded (1.9 MB) in a
``<script type="application/octet-stream">`` tag, and a small loader inflates it with the
browser's own ``DecompressionStream`` (Chromium 80, Firefox 113, Safari 16.4), runs it as an
inline script and draws the figures: nothing is requested, the page opens offline.

Figures added with :meth:`PageFigures.div` travel the same way: their JSON, gzip-compressed in
one blob, drawn into ``<div class="plot" data-fig="K">`` once plotly is there.  Figures written
by ``fig.to_html(include_plotlyjs=False)`` (other sections) also work: until plotly is loaded,
``window.Plotly`` is a stand-in whose ``newPlot`` queues the call and returns a promise, so
their ``.then(...)`` chains run against the real plotly.

Figures are drawn lazily: those on screen at load first, the others as they come within 800
px of the viewport (an IntersectionObserver); each drawn div gets ``data-drawn="1"``.  Once
the figures on screen are drawn the loader sets ``window.__report = {done: true, ms, load_ms,
figures, drawn}`` (``ms``: milliseconds from navigation start; ``load_ms``: inflating and
running plotly.js): the browser test's render time.
"""

from __future__ import annotations

import base64
import gzip
import json

LOADER = r"""
(function(){
  const queue = [];
  window.Plotly = {newPlot: function(){ const a = arguments;
    return new Promise((res, rej) => queue.push([a, res, rej])); }};
  window.__report = {done: false};
  // plotly rejects the promise of an animation that another interrupts (pause, or the slider
  // during play) with no reason, and its buttons do not catch it: not an error of the page
  window.addEventListener('unhandledrejection', e => { if (e.reason === undefined)
    e.preventDefault(); });
  async function inflate(id){
    const b64 = document.getElementById(id).textContent.trim();
    const bin = Uint8Array.from(atob(b64), c => c.charCodeAt(0));
    const s = new Blob([bin]).stream().pipeThrough(new DecompressionStream('gzip'));
    return await new Response(s).text();
  }
  let figs = null;
  const pending = new Map();  // div -> () => promise that draws it
  async function draw(div){
    const job = pending.get(div);
    if (!job) return;
    pending.delete(div);
    await job();
    div.dataset.drawn = '1';
    window.__report.drawn = (window.__report.drawn || 0) + 1;
  }
  function near(div){
    const r = div.getBoundingClientRect();
    return r.bottom > -MARGIN && r.top < window.innerHeight + MARGIN;
  }
  const MARGIN = 800;  // px: start drawing a figure this far before it scrolls into view
  async function main(){
    const t0 = performance.now();
    const js = await inflate('plotly-js-gz');
    const el = document.createElement('script');
    el.textContent = js;
    document.head.appendChild(el);
    figs = JSON.parse(await inflate('report-figures-gz'));
    const t1 = performance.now();
    for (const [a, res, rej] of queue) {
      const div = typeof a[0] === 'string' ? document.getElementById(a[0]) : a[0];
      div.classList.add('plot');
      pending.set(div, () => Plotly.newPlot.apply(null, a).then(res, rej));
    }
    for (const div of document.querySelectorAll('div.plot[data-fig]')) {
      const f = figs[+div.dataset.fig];
      pending.set(div, async () => {
        div.style.minHeight = '';
        await Plotly.newPlot(div, f.data, f.layout, f.config);
        if (f.frames) await Plotly.addFrames(div, f.frames);
      });
    }
    const all = Array.from(pending.keys());
    // what is on screen now is drawn before the page reports itself done; the rest as it
    // comes near the viewport (a long page of figures would otherwise take tens of seconds)
    for (const div of all.filter(near)) await draw(div);
    const io = new IntersectionObserver((entries) => {
      for (const e of entries) if (e.isIntersecting) { io.unobserve(e.target); draw(e.target); }
    }, {rootMargin: MARGIN + 'px 0px'});
    for (const div of all) if (pending.has(div)) io.observe(div);
    window.__report = Object.assign(window.__report, {done: true, ms: performance.now(),
      load_ms: t1 - t0, figures: all.length});
  }
  if (document.readyState === 'loading') document.addEventListener('DOMContentLoaded', main);
  else main();
})();
"""


def _blob(data: bytes) -> str:
    return base64.b64encode(gzip.compress(data, compresslevel=9, mtime=0)).decode("ascii")


class PageFigures:
    """The figures of one page; :meth:`div` places one, :meth:`head` embeds plotly and all."""

    def __init__(self) -> None:
        self._figs: list[dict] = []

    def div(self, fig, *, css_class: str = "plot") -> str:
        """A placeholder div for plotly figure ``fig`` (drawn by the loader)."""
        import plotly.io as pio

        k = len(self._figs)
        spec = json.loads(pio.to_json(fig, validate=False))
        spec["config"] = {"responsive": True, "displaylogo": False}
        self._figs.append(spec)
        h = int(spec["layout"].get("height") or 450)  # the page keeps its length while drawing
        return f'<div class="{css_class}" data-fig="{k}" style="min-height:{h}px"></div>'

    def __len__(self) -> int:
        return len(self._figs)

    def head(self) -> str:
        """The ``<script>`` tags for the page's head: plotly.js, the figures, the loader."""
        import plotly.offline

        js = plotly.offline.get_plotlyjs().encode("utf-8")
        figs = json.dumps(self._figs, separators=(",", ":")).encode("utf-8")
        return (
            '<script type="application/octet-stream" id="plotly-js-gz">'
            f"{_blob(js)}</script>\n"
            '<script type="application/octet-stream" id="report-figures-gz">'
            f"{_blob(figs)}</script>\n"
            f"<script>{LOADER}</script>"
        )

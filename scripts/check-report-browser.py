#!/usr/bin/env python3
"""Renders gantry reports in headless Chromium at 800 px and checks what a reader sees.

    scripts/check-report-browser.py out/paper/report.html [more/report.html ...]

For each report it asserts, in the browser's own layout:
  * the page does not scroll sideways at 800 px (document scrollWidth <= viewport width), and
    no element outside a scroll box (.tw tables, pre) sticks out past the right edge;
  * every figure of the index is on the page, its inline SVG drawn with a non-zero size no
    wider than the viewport, and its PNG file (linked beside it) loads as an image.
The report is not modified: an instrumented copy goes to a temporary folder, with a <base>
pointing at the report's folder so figures/ resolves. Exit code 0 when every report passes,
1 otherwise (each failure printed). Needs Debian's `chromium` (installed by .ci/run).
"""

import json
import os
import re
import shutil
import subprocess
import sys
import tempfile

WIDTH = 800

CHECK_JS = r"""
<script>
(function () {
  var pngs = [];
  document.querySelectorAll('figure figcaption a[href$=".png"]').forEach(function (a) {
    var img = new Image();
    img.src = a.getAttribute('href');
    img.style.display = 'none';
    document.body.appendChild(img);
    pngs.push([a.getAttribute('href'), img]);
  });
  window.addEventListener('load', function () {
    var vw = document.documentElement.clientWidth;
    var out = {
      viewport: vw,
      scrollWidth: document.documentElement.scrollWidth,
      indexed: [], figures: [], pngs: [], overflowing: []
    };
    document.querySelectorAll('nav ol li > a[href^="#"]').forEach(function (a) {
      out.indexed.push(a.getAttribute('href').slice(1));
    });
    document.querySelectorAll('figure').forEach(function (f) {
      var s = f.querySelector('svg');
      var r = s ? s.getBoundingClientRect() : {width: 0, height: 0, right: 0};
      out.figures.push({id: f.id, width: r.width, height: r.height, right: r.right});
    });
    pngs.forEach(function (p) {
      out.pngs.push({href: p[0], ok: p[1].complete && p[1].naturalWidth > 0});
    });
    document.querySelectorAll('body *').forEach(function (e) {
      if (e.closest('.tw, pre, script, style') || e.tagName === 'IMG') return;
      var r = e.getBoundingClientRect();
      if (r.width > 0 && r.right > vw + 1) {
        out.overflowing.push(e.tagName.toLowerCase() + (e.id ? '#' + e.id : '') +
                             ' right=' + Math.round(r.right));
      }
    });
    var pre = document.createElement('pre');
    pre.id = 'gantry-browser-check';
    pre.textContent = JSON.stringify(out);
    document.body.appendChild(pre);
  });
})();
</script>
"""


def chromium():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    sys.exit("check-report-browser: no chromium found (apt-get install -y chromium)")


def measure(report, tmp):
    folder = os.path.dirname(os.path.abspath(report))
    with open(report, encoding="utf-8") as f:
        html = f.read()
    base = '<base href="file://%s/">' % folder
    html = html.replace("<head>", "<head>" + base, 1)
    html = html.replace("</body>", CHECK_JS + "</body>", 1)
    page = os.path.join(tmp, "report.html")
    with open(page, "w", encoding="utf-8") as f:
        f.write(html)
    cmd = [
        chromium(), "--headless", "--no-sandbox", "--disable-gpu",
        "--allow-file-access-from-files", "--hide-scrollbars",
        "--window-size=%d,2000" % WIDTH, "--virtual-time-budget=20000",
        "--user-data-dir=" + os.path.join(tmp, "profile"), "--dump-dom", "file://" + page,
    ]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    m = re.search(r'<pre id="gantry-browser-check">(.*?)</pre>', res.stdout, re.S)
    if not m:
        raise RuntimeError("chromium printed no result (exit %d): %s"
                           % (res.returncode, res.stderr[-2000:]))
    text = m.group(1).replace("&quot;", '"').replace("&lt;", "<").replace("&gt;", ">")
    return json.loads(text.replace("&amp;", "&"))


def problems(r):
    out = []
    vw = r["viewport"]
    if vw > WIDTH or vw < WIDTH - 40:
        out.append("viewport is %d px, expected about %d" % (vw, WIDTH))
    if r["scrollWidth"] > vw:
        out.append("the page scrolls sideways: scrollWidth %d > %d" % (r["scrollWidth"], vw))
    for e in r["overflowing"][:10]:
        out.append("sticks out past %d px: %s" % (vw, e))
    ids = [f["id"] for f in r["figures"]]
    if not r["indexed"]:
        out.append("the figure index is empty")
    for i in r["indexed"]:
        if i not in ids:
            out.append("indexed figure %s is not on the page" % i)
    for f in r["figures"]:
        if not (f["width"] > 100 and f["height"] > 50):
            out.append("figure %s drawn at %.0f x %.0f px" % (f["id"], f["width"], f["height"]))
        if f["right"] > vw + 1:
            out.append("figure %s reaches %.0f px" % (f["id"], f["right"]))
    if len(r["pngs"]) != len(r["figures"]):
        out.append("%d PNG links for %d figures" % (len(r["pngs"]), len(r["figures"])))
    for p in r["pngs"]:
        if not p["ok"]:
            out.append("PNG %s did not load" % p["href"])
    return out


def main(argv):
    if len(argv) < 2:
        sys.exit(__doc__)
    failed = False
    for report in argv[1:]:
        if not os.path.isfile(report):
            print("%s: no such file" % report)
            failed = True
            continue
        with tempfile.TemporaryDirectory() as tmp:
            r = measure(report, tmp)
        bad = problems(r)
        status = "FAIL" if bad else "ok"
        print("%s: %s — %d figures drawn, %d PNGs loaded, page %d px wide at %d px"
              % (status, report, len(r["figures"]), sum(p["ok"] for p in r["pngs"]),
                 r["scrollWidth"], r["viewport"]))
        for b in bad:
            print("  " + b)
        failed |= bool(bad)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

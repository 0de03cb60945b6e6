// The amca viewer: one page, no network. Data comes from <script id="amca-data">.
// State for tests: document.body.dataset.{ready,t,q1,q2,y1,y2,yt1,yt2} (the first run),
// data attributes on each canvas, and window.viewer.{seek,play,pause,state,layout,
// layoutTimePlot}. The address's #t=… is a time to open at; PNG / SVG buttons save the view.
(function () {
  "use strict";
  var T0 = performance.now();
  var data = JSON.parse(document.getElementById("amca-data").textContent);
  var app = document.getElementById("app");
  var DPR = Math.max(1, Math.min(window.devicePixelRatio || 1, 3));

  function el(tag, attrs, children) {
    var e = document.createElement(tag);
    if (attrs) {
      for (var k in attrs) {
        if (k === "text") e.textContent = attrs[k];
        else if (k === "className") e.className = attrs[k];
        else e.setAttribute(k, attrs[k]);
      }
    }
    (children || []).forEach(function (c) { e.appendChild(c); });
    return e;
  }

  function fmt(v, d) {
    if (v === null || v === undefined || !isFinite(v)) return "—";
    return Number(v).toFixed(d === undefined ? 3 : d);
  }

  // Nice tick values covering [lo, hi], about n of them.
  function ticks(lo, hi, n) {
    if (!(hi > lo)) return [lo];
    var span = hi - lo, step = Math.pow(10, Math.floor(Math.log10(span / n)));
    var err = span / n / step;
    if (err >= 7.5) step *= 10; else if (err >= 3.5) step *= 5; else if (err >= 1.5) step *= 2;
    var out = [], v = Math.ceil(lo / step - 1e-9) * step;
    for (; v <= hi + step * 1e-9; v += step) out.push(Math.abs(v) < step * 1e-9 ? 0 : v);
    return out;
  }

  function tickLabel(v) {
    var a = Math.abs(v);
    if (a === 0) return "0";
    if (a >= 1e5 || a < 1e-3) return v.toExponential(0);
    return String(parseFloat(v.toPrecision(6)));
  }

  // Sizes a canvas to its CSS box times the pixel ratio; returns a context in CSS px.
  function fit(canvas) {
    var r = canvas.getBoundingClientRect();
    var w = Math.max(50, Math.round(r.width)), h = Math.max(50, Math.round(r.height));
    if (canvas.width !== w * DPR || canvas.height !== h * DPR) {
      canvas.width = w * DPR;
      canvas.height = h * DPR;
    }
    var ctx = canvas.getContext("2d");
    ctx.setTransform(DPR, 0, 0, DPR, 0, 0);
    return { ctx: ctx, w: w, h: h };
  }

  // Binary search: the last index with t[i] <= x (0 if none).
  function lastAtOrBefore(t, x) {
    var lo = 0, hi = t.length - 1;
    if (hi < 0 || x <= t[0]) return 0;
    if (x >= t[hi]) return hi;
    while (hi - lo > 1) {
      var mid = (lo + hi) >> 1;
      if (t[mid] <= x) lo = mid; else hi = mid;
    }
    return lo;
  }

  // Linear interpolation of column c at time x (held columns: the sample at or before x).
  function sample(t, c, x, held) {
    var i = lastAtOrBefore(t, x);
    if (held || i >= t.length - 1 || x <= t[0]) return c[i];
    var a = t[i], b = t[i + 1];
    if (!(b > a)) return c[i];
    var f = (x - a) / (b - a);
    return c[i] + f * (c[i + 1] - c[i]);
  }

  // ------------------------------------------------------------------ layout
  // Text on the canvases goes through boxes: each label's box (its font's ascent and
  // descent, so one row has one height) is computed before it is drawn, labels that would
  // overlap one already placed are dropped, and what was drawn is kept per canvas for
  // window.viewer.layout(id) (the browser suite checks that no two boxes overlap).
  var FAMILY = '"DejaVu Sans", "Helvetica Neue", Arial, sans-serif';
  var FONT = "11px " + FAMILY;
  var KEY_FONT = "bold 12px " + FAMILY;
  var LAYOUT = {};
  var scratch = null, measured = new Map();
  // Width, ascent and descent of s in font (remembered: labels repeat every frame).
  function measure(font, s) {
    var key = font + "\n" + s, got = measured.get(key);
    if (got) return got;
    if (!scratch) scratch = document.createElement("canvas").getContext("2d");
    if (scratch.font !== font) scratch.font = font;
    var m = scratch.measureText(s), px = Number((/(\d+(?:\.\d+)?)px/.exec(font) || [0, 11])[1]);
    got = {
      w: m.width,
      asc: isFinite(m.fontBoundingBoxAscent) ? m.fontBoundingBoxAscent : 0.8 * px,
      desc: isFinite(m.fontBoundingBoxDescent) ? m.fontBoundingBoxDescent : 0.25 * px
    };
    if (measured.size > 20000) measured.clear();
    measured.set(key, got);
    return got;
  }
  function width(font, s) { return measure(font, s).w; }
  // The box of `s` drawn with its baseline at y, starting at, centred on or ending at x.
  function textBox(font, s, x, y, align, kind) {
    var m = measure(font, s);
    var x0 = align === "center" ? x - m.w / 2 : align === "right" ? x - m.w : x;
    return { kind: kind || "", text: s, font: font, bx: x0, by: y, x0: x0, y0: y - m.asc, x1: x0 + m.w, y1: y + m.desc };
  }
  function overlap(a, b, gap) {
    gap = gap || 0;
    return a.x0 < b.x1 + gap && b.x0 < a.x1 + gap && a.y0 < b.y1 + gap && b.y0 < a.y1 + gap;
  }
  function within(a, r) { return a.x0 >= r.x0 - 0.01 && a.x1 <= r.x1 + 0.01 && a.y0 >= r.y0 - 0.01 && a.y1 <= r.y1 + 0.01; }
  // Labels in order of priority: one that leaves `bounds` or comes within `gap` px of one
  // kept is dropped.
  function keepApart(labels, bounds, gap) {
    var kept = [];
    labels.forEach(function (b) {
      if (bounds && !within(b, bounds)) return;
      for (var i = 0; i < kept.length; i++) if (overlap(kept[i], b, gap)) return;
      kept.push(b);
    });
    return kept;
  }
  function drawText(ctx, b, color) {
    ctx.font = b.font; ctx.fillStyle = b.color || color; ctx.textAlign = "left"; ctx.textBaseline = "alphabetic";
    ctx.fillText(b.text, b.bx, b.by);
  }
  // Nice ticks over [lo, hi], at most n, spaced so that labels `size(label)` px long along
  // an axis `room` px long keep `gap` px apart.
  function fittedTicks(lo, hi, n, room, size, gap) {
    var t = [lo];
    for (var k = n; k >= 1; k--) {
      t = ticks(lo, hi, k);
      if (t.length < 2) return t;
      var step = (t[1] - t[0]) / (hi - lo) * room, need = 0;
      t.forEach(function (v) { need = Math.max(need, size(tickLabel(v))); });
      if (step >= need + gap) return t;
    }
    return t;
  }
  // Wraps key items ({text, font, sample: px of line sample before the text}) in rows
  // from x = 8 within width w; the first baseline at y0, rows `rowH` apart. Returns the
  // items' boxes (sample and text together) and the y below the last row.
  function wrapKey(items, w, y0, rowH, gap) {
    var x = 8, row = 0, out = [];
    items.forEach(function (it) {
      var lead = it.sample ? it.sample + 5 : 0;
      var iw = lead + width(it.font, it.text);
      if (x > 8 && x + iw > w - 8) { row++; x = 8; }
      var b = textBox(it.font, it.text, x + lead, y0 + row * rowH, "left", "key");
      b.x0 = x; b.color = it.color; b.item = it;
      if (it.sample) b.sample = { x0: x, x1: x + it.sample, y: b.by - 4 };
      out.push(b);
      x += iw + gap;
    });
    var last = out.length ? out[out.length - 1] : null;
    return { boxes: out, bottom: last ? last.y1 : y0 };
  }

  // The layout of a time plot w × h px over t in [0, T] and values in yr: the key rows
  // (the θ̂ panel's), the plot area, the ticks and every label's box. The axis title
  // "t (s)" sits right of the axis, after the room the last tick label needs.
  function layoutTimePlot(w, h, T, yr, key) {
    var top = 8, keyBoxes = [];
    if (key && key.length) {
      var k = wrapKey(key, w, 14, 17, 14);
      keyBoxes = k.boxes;
      top = Math.ceil(k.bottom) + 10;
    }
    var bottom = 24, lineH = measure(FONT, "0").asc + measure(FONT, "0").desc;
    var plotH = Math.max(10, h - top - bottom);
    var yt = fittedTicks(yr[0], yr[1], 5, plotH, function () { return lineH; }, 4);
    var yw = 0;
    yt.forEach(function (v) { yw = Math.max(yw, width(FONT, tickLabel(v))); });
    var l = Math.max(36, Math.ceil(yw) + 12);
    var title = "t (s)", tw = width(FONT, title), xw = 0;
    ticks(0, T, 10).forEach(function (v) { xw = Math.max(xw, width(FONT, tickLabel(v))); });
    var r = Math.ceil(xw / 2 + 10 + tw + 4);
    var P = { x0: l, y0: top, x1: Math.max(l + 10, w - r), y1: top + plotH };
    var X = function (t) { return P.x0 + (T > 0 ? t / T : 0) * (P.x1 - P.x0); };
    var Y = function (v) { return P.y0 + (1 - (v - yr[0]) / (yr[1] - yr[0])) * (P.y1 - P.y0); };
    var xt = fittedTicks(0, T, 10, P.x1 - P.x0, function (s) { return width(FONT, s); }, 10);
    var base = P.y1 + 16;
    var labels = keyBoxes.slice();
    labels.push(textBox(FONT, title, w - 4, base, "right", "title"));
    xt.forEach(function (v) { labels.push(textBox(FONT, tickLabel(v), X(v), base, "center", "x")); });
    yt.forEach(function (v) { labels.push(textBox(FONT, tickLabel(v), P.x0 - 6, Y(v) + 4, "right", "y")); });
    return {
      w: w, h: h, plot: P, xTicks: xt, yTicks: yt, yRange: yr, T: T,
      labels: keepApart(labels, { x0: 0, y0: 0, x1: w, y1: h }, 2)
    };
  }

  // ------------------------------------------------------------------ runs
  function runsPage(data) {
    var runs = data.runs;
    var T = 0;
    runs.forEach(function (r) {
      var s = r.s, n = s.t.length;
      r.visible = true;
      r.T = n ? s.t[n - 1] : 0;
      T = Math.max(T, r.T, isFinite(r.meta.duration) ? r.meta.duration : 0);
      // Arm positions over the run (for the view's bounds and the tip path).
      r.elbow = []; r.tip = [];
      var l1 = r.meta.l[0], l2 = r.meta.l[1];
      for (var k = 0; k < n; k++) {
        var q1 = s.q1[k], q2 = s.q2[k];
        var ex = l1 * Math.cos(q1), ey = l1 * Math.sin(q1);
        r.elbow.push([ex, ey]);
        r.tip.push([ex + l2 * Math.cos(q1 + q2), ey + l2 * Math.sin(q1 + q2)]);
      }
      r.parameters = r.parameters || [];
    });
    var state = { t: 0, playing: false, speed: 1, last: null, zoom: "path" };
    var many = runs.length > 1;
    // A run's name where room is short (canvas keys and readouts); the DOM shows it whole.
    function short(s) { return s.length > 24 ? s.slice(0, 23) + "…" : s; }
    // Run folders name no joints (summary.json and scenario.toml carry none, whatever the
    // arm): the joints are run.csv's q1 and q2.
    var JOINTS = ["q1", "q2"];

    // Legend with show/hide, and each run's verdict as summary.json has it.
    var legend = document.getElementById("legend");
    function verdictText(v) {
      if (!v) return "no verdict";
      return v.pass ? "verdict: pass" : "verdict: FAIL (" + v.failed.join(", ") + ")";
    }
    runs.forEach(function (r, k) {
      var cb = el("input", { type: "checkbox", "data-run": String(k) });
      cb.checked = true;
      cb.addEventListener("change", function () { r.visible = cb.checked; redrawStatic(); draw(); });
      var text = r.label + (r.status && r.status !== "ok" ? " (" + r.status + ")" : "") +
        (r.meta.from_file ? "" : " · default scenario");
      var badge = el("span", { className: "badge " + (r.verdict ? (r.verdict.pass ? "pass" : "fail") : "none"), text: verdictText(r.verdict) });
      var label = el("label", {}, [cb, el("span", { className: "swatch", style: "background:" + r.color }), el("span", { text: text }), badge]);
      if (r.verdict && r.verdict.warnings.length) { label.title = r.verdict.warnings.join("\n"); }
      legend.appendChild(label);
    });

    // Controls.
    var play = el("button", { id: "play", type: "button", text: "▶ play" });
    var speed = el("select", { id: "speed", title: "playback speed" });
    [0.1, 0.25, 0.5, 1, 2, 4].forEach(function (v) {
      var o = el("option", { value: String(v), text: v + "×" });
      if (v === 1) o.selected = true;
      speed.appendChild(o);
    });
    var scrub = el("input", { id: "scrub", type: "range", min: "0", max: String(T), step: "0.001", value: "0", "aria-label": "time" });
    var timeOut = el("span", { id: "time", className: "time" });
    var linkBtn = el("button", { id: "link-time", type: "button", text: "link to this time", title: "put this time in the page's address (#t=…)" });
    var pngBtn = el("button", { id: "export-png", type: "button", text: "PNG", title: "save the view as it is now as a PNG image" });
    var svgBtn = el("button", { id: "export-svg", type: "button", text: "SVG", title: "save the view as an SVG: text and boxes as SVG, each canvas embedded as a PNG image" });
    var status = el("span", { id: "status", className: "status", "aria-live": "polite", "data-no-export": "" });
    app.appendChild(el("div", { className: "controls" }, [play, speed, scrub, timeOut, linkBtn, pngBtn, svgBtn, status]));

    var arm = el("canvas", { id: "arm", className: "square" });
    var img = el("canvas", { id: "image", className: "square" });
    var zoomBtn = el("button", { id: "zoom", type: "button", text: "whole sensor" });
    var armRead = el("div", { id: "arm-readout", className: "readout" });
    var imgRead = el("div", { id: "image-readout", className: "readout" });
    app.appendChild(el("div", { className: "views" }, [
      el("div", { className: "card" }, [el("h2", {}, [el("span", { text: "the arm in its plane (m), camera field of view shaded" })]), arm, armRead]),
      el("div", { className: "card" }, [el("h2", {}, [el("span", { text: "camera image (px, v downwards): y, y_d, path so far, frames" }), zoomBtn]), img, imgRead])
    ]));
    var plotDefs = [
      { id: "plot-error", title: "tracking error Δy (px): Δy1 solid, Δy2 dashed; one colour per run", names: ["Δy1", "Δy2"], unit: "px", series: function (r) { return [[r.s.e1, []], [r.s.e2, [6, 4]]]; }, hlines: function () { return []; } },
      { id: "plot-voltage", title: "voltage V (V) per joint: " + JOINTS[0] + " solid, " + JOINTS[1] + " dashed; one colour per run; ±V_max grey", names: ["V(" + JOINTS[0] + ")", "V(" + JOINTS[1] + ")"], unit: "V", series: function (r) { return [[r.s.u1, []], [r.s.u2, [6, 4]]]; }, hlines: function () { var h = []; runs.forEach(function (r) { if (isFinite(r.meta.v_max)) { h.push(r.meta.v_max, -r.meta.v_max); } }); return h; } },
      { id: "plot-theta", title: "parameter estimates θ̂ and true θ: one colour per parameter, one line style per run (key above the plot)", theta: true }
    ];
    var plotsBox = el("div", { className: "plots" });
    plotDefs.forEach(function (p) {
      p.canvas = el("canvas", { id: p.id, className: "plot" + (p.theta ? " theta" : "") });
      p.readout = el("div", { id: p.id + "-readout", className: "readout" });
      plotsBox.appendChild(el("div", { className: "card" }, [el("h2", {}, [el("span", { text: p.title })]), p.canvas, p.readout]));
    });
    app.appendChild(plotsBox);

    var THETA_COLORS = ["#332288", "#cc6677", "#117733", "#88ccee", "#ddcc77", "#882255", "#44aa99", "#999933", "#aa4499", "#000000", "#e66101", "#5a5a5a"];
    // θ̂ of run k is drawn with RUN_DASHES[k]; the true θ dotted.
    var RUN_DASHES = [[], [8, 4], [12, 3, 3, 3], [4, 2]];
    var TRUTH_DASH = [1, 3];
    function runDash(k) { return RUN_DASHES[k % RUN_DASHES.length]; }
    function hat(name) { return name ? name.charAt(0) + "\u0302" + name.slice(1) : name; }
    var nTheta = 0;
    runs.forEach(function (r) { nTheta = Math.max(nTheta, r.th.length); });
    // Parameter j as the runs name it (summary.json's `parameters`; θ̂1… without it).
    function paramInfo(j) {
      var names = [], unit = "", what = "";
      runs.forEach(function (r) {
        if (j >= r.th.length) return;
        var p = r.parameters[j] || {};
        var n = p.name || "θ" + (j + 1);
        if (names.indexOf(n) < 0) names.push(n);
        if (!unit && p.unit) unit = p.unit;
        if (!what && p.what) what = p.what;
      });
      return { names: names, key: names.map(hat).join(" / "), unit: unit, what: what };
    }
    var PARAMS = [];
    for (var j = 0; j < nTheta; j++) PARAMS.push(paramInfo(j));

    // θ̂ at the cursor: what each parameter is (summary.json) and each run's value.
    var thetaRows = [];
    (function thetaTable() {
      var p = plotDefs[2];
      var head = [el("th", { text: "" }), el("th", { text: "parameter" }), el("th", { text: "unit" }), el("th", { text: "what" })];
      runs.forEach(function (r) {
        head.push(el("th", { className: "num", text: (many ? short(r.label) + " " : "") + "θ̂(t)" }));
        head.push(el("th", { className: "num", text: (many ? short(r.label) + " " : "") + "θ" }));
      });
      var body = PARAMS.map(function (info, j) {
        var cells = [
          el("td", {}, [el("span", { className: "swatch", style: "background:" + THETA_COLORS[j % THETA_COLORS.length] })]),
          el("td", { text: info.names.join(" / ") }), el("td", { text: info.unit }), el("td", { text: info.what })
        ];
        var vals = runs.map(function (r) {
          var est = el("td", { className: "num" }), tru = el("td", { className: "num", text: fmtSig(r.true_theta[j]) });
          cells.push(est, tru);
          return est;
        });
        thetaRows.push(vals);
        return el("tr", {}, cells);
      });
      var table = el("table", { className: "theta-table" }, [el("thead", {}, [el("tr", {}, head)]), el("tbody", {}, body)]);
      p.readout.appendChild(el("details", { open: "" }, [el("summary", { text: "θ̂ at the cursor and what each parameter is (summary.json's parameters)" }), table]));
    })();

    // The verdict of each run, as summary.json has it (sim::Verdict: pass, every check
    // with its measured value and threshold, the failed criteria's sentences).
    var verdictCard = el("div", { id: "verdict", className: "card" }, [el("h2", {}, [el("span", { text: "task verdict (summary.json): every criterion judged, its measured value and threshold" })])]);
    var verdictRuns = el("div", { className: "verdict-runs" });
    runs.forEach(function (r, k) {
      var v = r.verdict;
      var head = el("div", { className: "verdict-head" }, [
        el("span", { className: "swatch", style: "background:" + r.color }),
        el("span", { className: "run-name", text: r.label }),
        el("span", { className: "badge " + (v ? (v.pass ? "pass" : "fail") : "none"), text: verdictText(v) }),
        el("span", { className: "note", text: "status " + (r.status || "—") + (r.failure ? ": " + r.failure : "") +
          (v && v.settling_time !== null && v.settling_time !== undefined ? " · settling time " + fmtSig(v.settling_time) + " s" : "") })
      ]);
      var kids = [head];
      if (v) {
        var rows = v.checks.map(function (c) {
          var unit = c.unit ? " " + c.unit : "";
          return el("tr", { className: c.holds ? "holds" : "fails", "data-criterion": c.criterion }, [
            el("td", { text: c.criterion }), el("td", { text: c.measures }),
            el("td", { className: "num", text: fmtSig(c.measured) + unit }),
            el("td", { className: "num", text: (c.at_least ? "≥ " : "≤ ") + fmtSig(c.threshold) + unit }),
            el("td", { text: c.holds ? "✓ holds" : "✗ fails" })
          ]);
        });
        kids.push(el("table", { className: "verdict-table" }, [
          el("thead", {}, [el("tr", {}, ["criterion", "measures", "measured", "threshold", ""].map(function (s) { return el("th", { text: s }); }))]),
          el("tbody", {}, rows)
        ]));
        if (v.warnings.length) kids.push(el("ul", { className: "warnings" }, v.warnings.map(function (w) { return el("li", { text: w }); })));
      } else {
        kids.push(el("p", { className: "note", text: "summary.json holds no verdict (written before verdicts, or of another layout)." }));
      }
      verdictRuns.appendChild(el("div", { className: "verdict-run", "data-run": String(k), "data-pass": v ? String(v.pass) : "none" }, kids));
    });
    verdictCard.appendChild(verdictRuns);
    app.appendChild(verdictCard);
    app.appendChild(el("p", { className: "note", text: "Series decimated for display (run.csv keeps every step). Keys: space play/pause, ←/→ step 0.1 s. Click or drag a plot to seek. An address ending in #t=5.2 opens at 5.2 s. PNG: the view as drawn; SVG: the same with text and boxes as SVG and each canvas embedded as a PNG image." }));

    // World bounds of the arm view: base, every arm pose, field of view, target.
    function fov(r) {
      var m = r.meta, c = Math.cos(m.phi), s = Math.sin(m.phi);
      function un(u, v) {
        var du = (u - m.pp[0]) / m.al, dv = (v - m.pp[1]) / m.al;
        return [m.oc[0] + c * du + s * dv, m.oc[1] + s * du - c * dv];
      }
      return { un: un, corners: [un(0, 0), un(m.res[0], 0), un(m.res[0], m.res[1]), un(0, m.res[1])] };
    }
    runs.forEach(function (r) { r.fov = fov(r); });

    function worldBounds() {
      var b = [0, 0, 0, 0];
      function add(p) { b[0] = Math.min(b[0], p[0]); b[1] = Math.min(b[1], p[1]); b[2] = Math.max(b[2], p[0]); b[3] = Math.max(b[3], p[1]); }
      runs.forEach(function (r) {
        r.elbow.forEach(add); r.tip.forEach(add); r.fov.corners.forEach(add);
      });
      var pad = 0.06 * Math.max(b[2] - b[0], b[3] - b[1]);
      return [b[0] - pad, b[1] - pad, b[2] + pad, b[3] + pad];
    }
    var WB = worldBounds();

    function worldMap(w, h) {
      var sx = w / (WB[2] - WB[0]), sy = h / (WB[3] - WB[1]), s = Math.min(sx, sy);
      var ox = (w - s * (WB[2] - WB[0])) / 2, oy = (h - s * (WB[3] - WB[1])) / 2;
      return { s: s, x: function (x) { return ox + (x - WB[0]) * s; }, y: function (y) { return h - oy - (y - WB[1]) * s; } };
    }

    function drawArm() {
      var f = fit(arm), ctx = f.ctx, w = f.w, h = f.h, M = worldMap(w, h);
      state.armMap = M;
      ctx.clearRect(0, 0, w, h);
      // Grid every 0.1 m.
      ctx.strokeStyle = "#eeeeee"; ctx.lineWidth = 1;
      for (var gx = Math.ceil(WB[0] * 10) / 10; gx <= WB[2]; gx += 0.1) { ctx.beginPath(); ctx.moveTo(M.x(gx), 0); ctx.lineTo(M.x(gx), h); ctx.stroke(); }
      for (var gy = Math.ceil(WB[1] * 10) / 10; gy <= WB[3]; gy += 0.1) { ctx.beginPath(); ctx.moveTo(0, M.y(gy)); ctx.lineTo(w, M.y(gy)); ctx.stroke(); }
      var note = textBox(FONT, "grid 0.1 m · gravity ↓", 6, h - 6, "left", "note");
      LAYOUT.arm = { w: w, h: h, labels: [note] };
      var info = [];
      runs.forEach(function (r, k) {
        if (!r.visible) return;
        var s = r.s, m = r.meta;
        // Field of view.
        ctx.beginPath();
        r.fov.corners.forEach(function (p, i) { if (i) ctx.lineTo(M.x(p[0]), M.y(p[1])); else ctx.moveTo(M.x(p[0]), M.y(p[1])); });
        ctx.closePath();
        ctx.fillStyle = "rgba(120,160,220,0.08)"; ctx.fill();
        ctx.setLineDash([5, 4]); ctx.strokeStyle = "rgba(80,110,170,0.6)"; ctx.lineWidth = 1; ctx.stroke(); ctx.setLineDash([]);
        // Target y_f and the desired point now, in the plane.
        var yf = r.fov.un(m.target[0], m.target[1]);
        ctx.strokeStyle = "#000"; ctx.lineWidth = 1;
        ctx.beginPath(); ctx.arc(M.x(yf[0]), M.y(yf[1]), 6, 0, 2 * Math.PI); ctx.stroke();
        var yd = r.fov.un(sample(s.t, s.yd1, state.t), sample(s.t, s.yd2, state.t));
        cross(ctx, M.x(yd[0]), M.y(yd[1]), 5, "#000");
        // Tip path so far.
        var i = lastAtOrBefore(s.t, state.t);
        ctx.strokeStyle = r.color; ctx.globalAlpha = 0.5; ctx.lineWidth = 1.2;
        ctx.beginPath();
        for (var j = 0; j <= i; j++) { var p = r.tip[j]; if (j) ctx.lineTo(M.x(p[0]), M.y(p[1])); else ctx.moveTo(M.x(p[0]), M.y(p[1])); }
        ctx.stroke(); ctx.globalAlpha = 1;
        // The arm now (interpolated q).
        var q1 = sample(s.t, s.q1, state.t), q2 = sample(s.t, s.q2, state.t);
        var l1 = m.l[0], l2 = m.l[1];
        var e = [l1 * Math.cos(q1), l1 * Math.sin(q1)];
        var tp = [e[0] + l2 * Math.cos(q1 + q2), e[1] + l2 * Math.sin(q1 + q2)];
        var P0 = [M.x(0), M.y(0)], P1 = [M.x(e[0]), M.y(e[1])], P2 = [M.x(tp[0]), M.y(tp[1])];
        ctx.lineCap = "round";
        // Later runs narrower, so overlaid arms stay visible.
        ctx.strokeStyle = r.color; ctx.lineWidth = Math.max(3, 9 - 3 * k); ctx.globalAlpha = runs.length > 1 ? 0.8 : 1;
        ctx.beginPath(); ctx.moveTo(P0[0], P0[1]); ctx.lineTo(P1[0], P1[1]); ctx.lineTo(P2[0], P2[1]); ctx.stroke();
        ctx.globalAlpha = 1;
        [P0, P1].forEach(function (P) {
          ctx.beginPath(); ctx.arc(P[0], P[1], 6, 0, 2 * Math.PI); ctx.fillStyle = "#fff"; ctx.fill();
          ctx.lineWidth = 2.5; ctx.strokeStyle = "#333"; ctx.stroke();
        });
        // The target disc at the end effector.
        var rr = Math.max(4, m.r_t * M.s);
        ctx.beginPath(); ctx.arc(P2[0], P2[1], rr, 0, 2 * Math.PI); ctx.fillStyle = "#f2f2f2"; ctx.fill();
        ctx.lineWidth = 2; ctx.strokeStyle = "#111"; ctx.stroke();
        if (k === 0) {
          arm.dataset.elbowX = P1[0].toFixed(2); arm.dataset.elbowY = P1[1].toFixed(2);
          arm.dataset.tipX = P2[0].toFixed(2); arm.dataset.tipY = P2[1].toFixed(2);
          arm.dataset.q1 = q1.toFixed(6); arm.dataset.q2 = q2.toFixed(6);
        }
        info.push(r.label + ": " + JOINTS[0] + " = " + fmt(q1, 4) + " rad, " + JOINTS[1] + " = " + fmt(q2, 4) + " rad");
      });
      drawText(ctx, note, "#6b6b70");
      armRead.textContent = info.join(" · ");
    }

    function cross(ctx, x, y, s, color) {
      ctx.strokeStyle = color; ctx.lineWidth = 1.5;
      ctx.beginPath(); ctx.moveTo(x - s, y); ctx.lineTo(x + s, y); ctx.moveTo(x, y - s); ctx.lineTo(x, y + s); ctx.stroke();
    }

    // Image bounds: whole sensor, or the paths with a margin.
    function imageBounds() {
      var b = [Infinity, Infinity, -Infinity, -Infinity];
      function add(u, v) { if (isFinite(u) && isFinite(v)) { b[0] = Math.min(b[0], u); b[1] = Math.min(b[1], v); b[2] = Math.max(b[2], u); b[3] = Math.max(b[3], v); } }
      runs.forEach(function (r) {
        if (state.zoom === "sensor") { add(0, 0); add(r.meta.res[0], r.meta.res[1]); return; }
        for (var k = 0; k < r.s.t.length; k++) { add(r.s.yt1[k], r.s.yt2[k]); add(r.s.yd1[k], r.s.yd2[k]); }
        add(r.meta.target[0], r.meta.target[1]);
      });
      if (!isFinite(b[0])) b = [0, 0, 1024, 1024];
      var pad = Math.max(10, 0.15 * Math.max(b[2] - b[0], b[3] - b[1]));
      return [b[0] - pad, b[1] - pad, b[2] + pad, b[3] + pad];
    }
    var IB = imageBounds();

    // The image bounds IB fitted into the area A (aspect kept), both ways.
    function imageMap(A) {
      var aw = A.x1 - A.x0, ah = A.y1 - A.y0;
      var s = Math.min(aw / (IB[2] - IB[0]), ah / (IB[3] - IB[1]));
      var ox = A.x0 + (aw - s * (IB[2] - IB[0])) / 2, oy = A.y0 + (ah - s * (IB[3] - IB[1])) / 2;
      return {
        s: s,
        x: function (u) { return ox + (u - IB[0]) * s; }, y: function (v) { return oy + (v - IB[1]) * s; },
        u: function (x) { return IB[0] + (x - ox) / s; }, v: function (y) { return IB[1] + (y - oy) / s; }
      };
    }
    var IMAGE_KEY = ["● target now", "◯ yellow: last frame", "+ y_d", "◯ white: y_f", "· frames"];
    // The image panel: the key rows on top, the image area, u labels below it and v labels
    // left of it (outside the area: what is drawn in the image is clipped to it, so no
    // marker covers a label), ticks over the whole range the area shows.
    function layoutImage(w, h) {
      var key = wrapKey(IMAGE_KEY.map(function (s) { return { text: s, font: FONT, color: "#d0d0d8" }; }), w, 14, 15, 14);
      var top = Math.ceil(key.bottom) + 12, bottom = 20, right = 8, left = 34;
      var lineH = measure(FONT, "0").asc + measure(FONT, "0").desc;
      var A, M, tv, ur, vr;
      for (var pass = 0; pass < 3; pass++) {
        A = { x0: left, y0: top, x1: Math.max(left + 10, w - right), y1: Math.max(top + 10, h - bottom) };
        M = imageMap(A);
        ur = [M.u(A.x0), M.u(A.x1)]; vr = [M.v(A.y0), M.v(A.y1)];
        tv = fittedTicks(vr[0], vr[1], 8, A.y1 - A.y0, function () { return lineH; }, 6);
        var need = 0;
        tv.forEach(function (v) { need = Math.max(need, width(FONT, tickLabel(v))); });
        need = Math.max(24, Math.ceil(need) + 10);
        if (need === left) break;
        left = need;
      }
      var tu = fittedTicks(ur[0], ur[1], 8, A.x1 - A.x0, function (s) { return width(FONT, s); }, 12);
      var labels = key.boxes.slice();
      tu.forEach(function (u) { labels.push(textBox(FONT, tickLabel(u), M.x(u), h - 6, "center", "u")); });
      tv.forEach(function (v) { labels.push(textBox(FONT, tickLabel(v), A.x0 - 5, M.y(v) + 4, "right", "v")); });
      return {
        w: w, h: h, plot: A, map: M, uRange: ur, vRange: vr, uTicks: tu, vTicks: tv,
        labels: keepApart(labels, { x0: 0, y0: 0, x1: w, y1: h }, 2)
      };
    }

    function drawImage() {
      var f = fit(img), ctx = f.ctx, w = f.w, h = f.h;
      var L = layoutImage(w, h), M = L.map, A = L.plot;
      state.imgMap = M;
      LAYOUT.image = { w: w, h: h, plot: A, uRange: L.uRange, vRange: L.vRange, uTicks: L.uTicks, vTicks: L.vTicks, labels: L.labels };
      ctx.fillStyle = "#202024"; ctx.fillRect(0, 0, w, h);
      ctx.save();
      ctx.beginPath(); ctx.rect(A.x0, A.y0, A.x1 - A.x0, A.y1 - A.y0); ctx.clip();
      ctx.fillStyle = "#18181b"; ctx.fillRect(A.x0, A.y0, A.x1 - A.x0, A.y1 - A.y0);
      // Sensor area brighter; pixel grid over the whole area.
      var r0 = runs[0].meta;
      ctx.fillStyle = "#2c2c32";
      ctx.fillRect(M.x(0), M.y(0), r0.res[0] * M.s, r0.res[1] * M.s);
      ctx.strokeStyle = "#8a8a95"; ctx.lineWidth = 1;
      ctx.strokeRect(M.x(0), M.y(0), r0.res[0] * M.s, r0.res[1] * M.s);
      ctx.strokeStyle = "rgba(255,255,255,0.07)";
      L.uTicks.forEach(function (u) { ctx.beginPath(); ctx.moveTo(M.x(u), A.y0); ctx.lineTo(M.x(u), A.y1); ctx.stroke(); });
      L.vTicks.forEach(function (v) { ctx.beginPath(); ctx.moveTo(A.x0, M.y(v)); ctx.lineTo(A.x1, M.y(v)); ctx.stroke(); });
      cross(ctx, M.x(r0.pp[0]), M.y(r0.pp[1]), 6, "#777");
      var info = [];
      runs.forEach(function (r, k) {
        if (!r.visible) return;
        var s = r.s, i = lastAtOrBefore(s.t, state.t);
        // Desired path (whole), dashed.
        ctx.setLineDash([4, 4]); ctx.strokeStyle = "rgba(255,255,255,0.55)"; ctx.lineWidth = 1;
        ctx.beginPath();
        for (var j = 0; j < s.t.length; j++) { var X = M.x(s.yd1[j]), Y = M.y(s.yd2[j]); if (j) ctx.lineTo(X, Y); else ctx.moveTo(X, Y); }
        ctx.stroke(); ctx.setLineDash([]);
        // Target y_f.
        ctx.strokeStyle = "#fff"; ctx.beginPath(); ctx.arc(M.x(r.meta.target[0]), M.y(r.meta.target[1]), 7, 0, 2 * Math.PI); ctx.stroke();
        // Path so far (true projection).
        ctx.strokeStyle = r.color; ctx.lineWidth = 2;
        ctx.beginPath();
        for (j = 0; j <= i; j++) { X = M.x(s.yt1[j]); Y = M.y(s.yt2[j]); if (j) ctx.lineTo(X, Y); else ctx.moveTo(X, Y); }
        ctx.lineTo(M.x(sample(s.t, s.yt1, state.t)), M.y(sample(s.t, s.yt2, state.t)));
        ctx.stroke();
        // Frame instants so far: the received frames as dots.
        var fr = r.frames, nf = lastAtOrBefore(fr.t, state.t);
        if (fr.t.length && fr.t[0] <= state.t) {
          ctx.fillStyle = "rgba(255,255,255,0.8)";
          for (j = 0; j <= nf; j++) { ctx.fillRect(M.x(fr.y1[j]) - 1, M.y(fr.y2[j]) - 1, 2, 2); }
        }
        // Now: desired point, received frame (ring), true target disc.
        var yd1 = sample(s.t, s.yd1, state.t), yd2 = sample(s.t, s.yd2, state.t);
        cross(ctx, M.x(yd1), M.y(yd2), 7, "#ffffff");
        var y1 = sample(s.t, s.y1, state.t, true), y2 = sample(s.t, s.y2, state.t, true);
        var yt1 = sample(s.t, s.yt1, state.t), yt2 = sample(s.t, s.yt2, state.t);
        // True size of the target's image (ρ = α_λ r_t, spec 5.1); later runs smaller.
        var rho = Math.max(4, r.meta.al * r.meta.r_t * M.s * (k ? Math.max(0.35, 1 - 0.3 * k) : 1));
        var X1 = M.x(yt1), Y1 = M.y(yt2);
        ctx.beginPath(); ctx.arc(X1, Y1, rho, 0, 2 * Math.PI); ctx.fillStyle = r.color; ctx.fill();
        ctx.lineWidth = 1.5; ctx.strokeStyle = "#fff"; ctx.stroke();
        ctx.beginPath(); ctx.arc(M.x(y1), M.y(y2), rho + 4, 0, 2 * Math.PI); ctx.strokeStyle = "#ffd84a"; ctx.lineWidth = 1.5; ctx.stroke();
        if (k === 0) {
          img.dataset.markerX = X1.toFixed(2); img.dataset.markerY = Y1.toFixed(2);
          img.dataset.frameX = M.x(y1).toFixed(2); img.dataset.frameY = M.y(y2).toFixed(2);
          img.dataset.frames = String(fr.t.length ? nf + (fr.t[0] <= state.t ? 1 : 0) : 0);
          img.dataset.scale = M.s.toFixed(6);
        }
        info.push(r.label + ": y = (" + fmt(yt1, 2) + ", " + fmt(yt2, 2) + ") px, frame (" + fmt(y1, 2) + ", " + fmt(y2, 2) + "), y_d = (" + fmt(yd1, 2) + ", " + fmt(yd2, 2) + ")");
      });
      ctx.restore();
      ctx.strokeStyle = "#55555e"; ctx.lineWidth = 1;
      ctx.strokeRect(A.x0 - 0.5, A.y0 - 0.5, A.x1 - A.x0 + 1, A.y1 - A.y0 + 1);
      L.labels.forEach(function (b) { drawText(ctx, b, "#b0b0ba"); });
      imgRead.textContent = info.join(" · ");
    }

    // Time plots: static layer cached, cursor drawn on top.
    function plotRange(p) {
      var lo = Infinity, hi = -Infinity;
      function add(v) { if (v !== null && isFinite(v)) { if (v < lo) lo = v; if (v > hi) hi = v; } }
      runs.forEach(function (r) {
        if (!r.visible) return;
        if (p.theta) { r.th.forEach(function (c) { c.forEach(add); }); r.true_theta.forEach(add); }
        else p.series(r).forEach(function (sd) { sd[0].forEach(add); });
      });
      if (!p.theta) p.hlines().forEach(add);
      if (!isFinite(lo)) { lo = -1; hi = 1; }
      if (hi - lo < 1e-9) { lo -= 0.5; hi += 0.5; }
      var m = 0.06 * (hi - lo);
      return [lo - m, hi + m];
    }
    // The θ̂ panel's key: a colour per parameter (named as summary.json names it, with a
    // hat: the estimate), then the line style of each shown run and of the true θ.
    function thetaKey() {
      var items = PARAMS.map(function (info, j) {
        return { kind: "param", param: j, text: info.key, font: KEY_FONT, color: THETA_COLORS[j % THETA_COLORS.length] };
      });
      runs.forEach(function (r, k) {
        if (r.visible) items.push({ kind: "run", run: k, text: "θ̂ " + short(r.label), font: FONT, color: "#333", sample: 24, dash: runDash(k) });
      });
      items.push({ kind: "truth", text: "true θ", font: FONT, color: "#333", sample: 24, dash: TRUTH_DASH });
      return items;
    }
    function renderPlot(p) {
      var f = fit(p.canvas), w = f.w, h = f.h;
      var off = p.off || (p.off = document.createElement("canvas"));
      off.width = w * DPR; off.height = h * DPR;
      var ctx = off.getContext("2d"); ctx.setTransform(DPR, 0, 0, DPR, 0, 0);
      ctx.fillStyle = "#fff"; ctx.fillRect(0, 0, w, h);
      var yr = plotRange(p);
      var L = layoutTimePlot(w, h, T, yr, p.theta ? thetaKey() : null), P = L.plot;
      var X = function (t) { return P.x0 + (t / T) * (P.x1 - P.x0); };
      var Y = function (v) { return P.y0 + (1 - (v - yr[0]) / (yr[1] - yr[0])) * (P.y1 - P.y0); };
      p.X = X; p.w = w; p.h = h; p.L = L;
      L.lines = [];
      ctx.strokeStyle = "#ececec"; ctx.lineWidth = 1;
      L.xTicks.forEach(function (t) { ctx.beginPath(); ctx.moveTo(X(t), P.y0); ctx.lineTo(X(t), P.y1); ctx.stroke(); });
      L.yTicks.forEach(function (v) { ctx.beginPath(); ctx.moveTo(P.x0, Y(v)); ctx.lineTo(P.x1, Y(v)); ctx.stroke(); });
      ctx.strokeStyle = "#999"; ctx.strokeRect(P.x0, P.y0, P.x1 - P.x0, P.y1 - P.y0);
      ctx.save(); ctx.beginPath(); ctx.rect(P.x0, P.y0, P.x1 - P.x0, P.y1 - P.y0); ctx.clip();
      function line(t, c, color, dash, width) {
        ctx.strokeStyle = color; ctx.setLineDash(dash); ctx.lineWidth = width;
        ctx.beginPath();
        var started = false;
        for (var k = 0; k < t.length; k++) {
          var v = c[k]; if (v === null || !isFinite(v)) { started = false; continue; }
          if (started) ctx.lineTo(X(t[k]), Y(v)); else { ctx.moveTo(X(t[k]), Y(v)); started = true; }
        }
        ctx.stroke(); ctx.setLineDash([]);
      }
      if (!p.theta) {
        p.hlines().forEach(function (v) { line([0, T], [v, v], "#8a8a8a", [3, 4], 1); });
        runs.forEach(function (r) { if (r.visible) p.series(r).forEach(function (sd) { line(r.s.t, sd[0], r.color, sd[1], 1.3); }); });
      } else {
        runs.forEach(function (r, k) {
          if (!r.visible) return;
          r.th.forEach(function (c, j) {
            line(r.s.t, c, THETA_COLORS[j % THETA_COLORS.length], runDash(k), 1.5);
            L.lines.push({ run: k, param: j, what: "estimate", dash: runDash(k) });
          });
          r.true_theta.forEach(function (v, j) {
            line([0, T], [v, v], THETA_COLORS[j % THETA_COLORS.length], TRUTH_DASH, 1);
            L.lines.push({ run: k, param: j, what: "truth", dash: TRUTH_DASH });
          });
        });
      }
      ctx.restore();
      L.labels.forEach(function (b) {
        if (b.sample) {
          ctx.strokeStyle = "#333"; ctx.lineWidth = b.item.kind === "truth" ? 1.2 : 1.5; ctx.setLineDash(b.item.dash);
          ctx.beginPath(); ctx.moveTo(b.sample.x0, b.sample.y); ctx.lineTo(b.sample.x1, b.sample.y); ctx.stroke(); ctx.setLineDash([]);
        }
        drawText(ctx, b, "#555");
      });
      LAYOUT[p.id] = {
        w: w, h: h, plot: P, xTicks: L.xTicks, yTicks: L.yTicks, lines: L.lines,
        labels: L.labels.map(function (b) {
          return { kind: b.kind, text: b.text, x0: b.x0, y0: b.y0, x1: b.x1, y1: b.y1, color: b.color || null, dash: b.item && b.item.dash ? b.item.dash : null, run: b.item && b.item.run !== undefined ? b.item.run : null, param: b.item && b.item.param !== undefined ? b.item.param : null };
        }),
        cursor: []
      };
      p.canvas.dataset.lines = String(runs.filter(function (r) { return r.visible; }).length);
    }
    function fmtSig(v) {
      if (v === null || v === undefined || !isFinite(v)) return "—";
      if (v === 0) return "0";
      var a = Math.abs(v);
      if (a >= 1e6 || a < 1e-4) return v.toExponential(3);
      return String(parseFloat(v.toPrecision(4)));
    }
    function drawPlot(p) {
      var f = fit(p.canvas), ctx = f.ctx;
      if (!p.off || p.w !== f.w || p.h !== f.h) renderPlot(p);
      ctx.setTransform(1, 0, 0, 1, 0, 0);
      ctx.drawImage(p.off, 0, 0);
      ctx.setTransform(DPR, 0, 0, DPR, 0, 0);
      var P = p.L.plot, x = p.X(state.t);
      ctx.strokeStyle = "#e0245e"; ctx.lineWidth = 1.5;
      ctx.beginPath(); ctx.moveTo(x, P.y0); ctx.lineTo(x, P.y1); ctx.stroke();
      p.canvas.dataset.cursorX = x.toFixed(2);
      var shown = runs.filter(function (r) { return r.visible; });
      if (p.theta) {
        // The table under the plot: θ̂ of every run at the cursor.
        runs.forEach(function (r, k) {
          thetaRows.forEach(function (cells, j) {
            var c = r.th[j];
            cells[k].textContent = c ? fmtSig(sample(r.s.t, c, state.t)) : "—";
          });
        });
        return;
      }
      // Values at the cursor, one line per run shown, named when the page has several.
      var lines = shown.map(function (r) {
        var vals = p.series(r).map(function (sd) { return sample(r.s.t, sd[0], state.t); });
        return { r: r, vals: vals, text: (many ? short(r.label) + ": " : "") + vals.map(function (v) { return fmt(v, 3); }).join(" / ") };
      });
      var wmax = 0;
      lines.forEach(function (l) { wmax = Math.max(wmax, width(FONT, l.text)); });
      var x0 = x + 6;
      if (x0 + wmax > P.x1 - 4) x0 = x - 6 - wmax;
      x0 = Math.max(P.x0 + 4, x0);
      var boxes = lines.map(function (l, i) {
        var b = textBox(FONT, l.text, x0, P.y0 + 14 + 14 * i, "left", "cursor");
        b.color = l.r.color;
        return b;
      });
      boxes.forEach(function (b) {
        ctx.fillStyle = "rgba(255,255,255,0.85)"; ctx.fillRect(b.x0 - 2, b.y0, b.x1 - b.x0 + 4, b.y1 - b.y0);
        drawText(ctx, b, "#333");
      });
      LAYOUT[p.id].cursor = boxes.map(function (b) { return { text: b.text, x0: b.x0, y0: b.y0, x1: b.x1, y1: b.y1 }; });
      // The same in the readout under the plot, with the series' names and unit.
      p.readout.textContent = "";
      lines.forEach(function (l, i) {
        if (i) p.readout.appendChild(document.createTextNode(" · "));
        p.readout.appendChild(el("span", { className: "swatch", style: "background:" + l.r.color }));
        p.readout.appendChild(document.createTextNode(" " + l.r.label + ": " + l.vals.map(function (v, j) { return p.names[j] + " = " + fmt(v, 3) + " " + p.unit; }).join(", ")));
      });
      if (!lines.length) p.readout.textContent = "no run shown";
    }
    function redrawStatic() { plotDefs.forEach(function (p) { p.off = null; }); }
    function seekFromPlot(p, ev) {
      var rect = p.canvas.getBoundingClientRect();
      var x = ev.clientX - rect.left, P = p.L.plot;
      seek(((x - P.x0) / (P.x1 - P.x0)) * T);
    }
    plotDefs.forEach(function (p) {
      var down = false;
      p.canvas.addEventListener("pointerdown", function (ev) { down = true; pause(); seekFromPlot(p, ev); });
      p.canvas.addEventListener("pointermove", function (ev) { if (down) seekFromPlot(p, ev); });
      window.addEventListener("pointerup", function () { down = false; });
    });

    function draw() {
      drawArm();
      drawImage();
      plotDefs.forEach(drawPlot);
      var r = runs[0], s = r.s, t = state.t;
      var d = document.body.dataset;
      d.t = t.toFixed(6);
      d.q1 = sample(s.t, s.q1, t).toFixed(6);
      d.q2 = sample(s.t, s.q2, t).toFixed(6);
      d.y1 = sample(s.t, s.y1, t, true).toFixed(4);
      d.y2 = sample(s.t, s.y2, t, true).toFixed(4);
      d.yt1 = sample(s.t, s.yt1, t).toFixed(4);
      d.yt2 = sample(s.t, s.yt2, t).toFixed(4);
      d.playing = String(state.playing);
      timeOut.textContent = "t = " + t.toFixed(3) + " s / " + T.toFixed(2) + " s";
      if (document.activeElement !== scrub || !state.dragging) scrub.value = String(t);
    }

    function seek(t) {
      var x = Number(t);
      if (!isFinite(x)) x = 0;
      state.t = Math.max(0, Math.min(T, x));
      draw();
      return state.t;
    }
    function tick(ts) {
      if (!state.playing) return;
      if (state.last !== null) {
        var dt = Math.min(0.1, (ts - state.last) / 1000) * state.speed;
        state.t = Math.min(T, state.t + dt);
      }
      state.last = ts;
      draw();
      if (state.t >= T) { pause(); return; }
      requestAnimationFrame(tick);
    }
    function playFn() {
      if (state.playing) return;
      if (state.t >= T) state.t = 0;
      state.playing = true; state.last = null; play.textContent = "❚❚ pause";
      document.body.dataset.playing = "true";
      requestAnimationFrame(tick);
    }
    function pause() {
      state.playing = false; play.textContent = "▶ play";
      document.body.dataset.playing = "false";
    }
    play.addEventListener("click", function () { if (state.playing) pause(); else playFn(); });
    speed.addEventListener("change", function () { state.speed = Number(speed.value) || 1; });
    scrub.addEventListener("input", function () { state.dragging = true; pause(); seek(scrub.value); state.dragging = false; });
    zoomBtn.addEventListener("click", function () {
      state.zoom = state.zoom === "path" ? "sensor" : "path";
      zoomBtn.textContent = state.zoom === "path" ? "whole sensor" : "zoom to path";
      IB = imageBounds(); draw();
    });
    window.addEventListener("keydown", function (ev) {
      if (ev.target && ev.target.tagName === "SELECT") return;
      if (ev.key === " ") { ev.preventDefault(); if (state.playing) pause(); else playFn(); }
      else if (ev.key === "ArrowRight") { pause(); seek(state.t + 0.1); }
      else if (ev.key === "ArrowLeft") { pause(); seek(state.t - 0.1); }
    });
    var resizeTimer = null;
    window.addEventListener("resize", function () {
      clearTimeout(resizeTimer);
      resizeTimer = setTimeout(function () { redrawStatic(); draw(); }, 100);
    });

    // A link to a time: #t=5.2 in the address seeks there (on load and when it changes);
    // "link to this time" writes the cursor's time there.
    linkBtn.addEventListener("click", function () {
      var t = state.t.toFixed(3);
      location.hash = "t=" + t;
      status.textContent = "this time is in the address: #t=" + t;
    });
    window.addEventListener("hashchange", function () {
      var t = hashTime(location.hash);
      if (t === null || Math.abs(t - state.t) < 5e-4) return;
      pause(); seek(t);
    });

    // Export of the view as it is now.
    function stamp() { return "amca-view-t" + state.t.toFixed(3); }
    pngBtn.addEventListener("click", function () {
      exportPng(function (blob) {
        if (!blob) { status.textContent = "the PNG could not be made"; return; }
        save(stamp() + ".png", blob);
        status.textContent = "saved " + stamp() + ".png";
      });
    });
    svgBtn.addEventListener("click", function () {
      save(stamp() + ".svg", new Blob([exportSvg()], { type: "image/svg+xml" }));
      status.textContent = "saved " + stamp() + ".svg";
    });

    window.viewer = {
      seek: seek,
      play: playFn,
      pause: pause,
      duration: T,
      // Where a point of the plane (m) / of the image (px) is drawn, in CSS px of the canvas.
      armToCanvas: function (x, y) { var M = state.armMap; return [M.x(x), M.y(y)]; },
      imageToCanvas: function (u, v) { var M = state.imgMap; return [M.x(u), M.y(v)]; },
      // What a canvas has drawn where: its plot area, ticks and every label's box (CSS px).
      layout: function (id) { return JSON.parse(JSON.stringify(LAYOUT[id] || null)); },
      // The time-plot layout for any size (pure; what renderPlot draws).
      layoutTimePlot: function (w, h, t, yr, withKey) {
        var L = layoutTimePlot(w, h, t, yr, withKey ? thetaKey() : null);
        return JSON.parse(JSON.stringify({ plot: L.plot, xTicks: L.xTicks, yTicks: L.yTicks, labels: L.labels.map(function (b) { return { kind: b.kind, text: b.text, x0: b.x0, y0: b.y0, x1: b.x1, y1: b.y1 }; }) }));
      },
      state: function () {
        return {
          t: state.t, playing: state.playing, speed: state.speed,
          runs: runs.map(function (r) {
            var s = r.s, t = state.t;
            return {
              label: r.label, q1: sample(s.t, s.q1, t), q2: sample(s.t, s.q2, t),
              y1: sample(s.t, s.y1, t, true), y2: sample(s.t, s.y2, t, true),
              yt1: sample(s.t, s.yt1, t), yt2: sample(s.t, s.yt2, t),
              yd1: sample(s.t, s.yd1, t), yd2: sample(s.t, s.yd2, t),
              e1: sample(s.t, s.e1, t), e2: sample(s.t, s.e2, t),
              u1: sample(s.t, s.u1, t), u2: sample(s.t, s.u2, t)
            };
          })
        };
      }
    };
    var t0 = hashTime(location.hash);
    if (t0 !== null) state.t = Math.max(0, Math.min(T, t0));
    draw();
    document.body.dataset.drawMs = (performance.now() - T0).toFixed(1);
    document.body.dataset.ready = "true";
  }

  // The time in an address's fragment: #t=5.2 (also among other key=value pairs joined
  // by & or ;), null without one.
  function hashTime(hash) {
    var m = /(?:^#|[&;])t=([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)(?:$|[&;])/.exec(hash || "");
    return m ? Number(m[1]) : null;
  }

  // ------------------------------------------------------------------ export
  // The view as the page shows it now, from the top of the page to the end of its last
  // card, as a list of what to paint: boxes (backgrounds, borders), text (one item per
  // line box, with its element's font and colour) and each canvas as an image. Controls
  // (buttons, the slider, inputs) and messages are left out; the time shown is kept.
  function exportScene() {
    var sx = window.scrollX, sy = window.scrollY;
    window.scrollTo(0, 0);
    var root = document.documentElement, R = root.getBoundingClientRect();
    var W = Math.ceil(Math.max(root.scrollWidth, document.body.scrollWidth));
    var H = Math.ceil(Math.max(root.scrollHeight, document.body.scrollHeight));
    var items = [];
    var range = document.createRange();
    function transparent(c) { return !c || c === "transparent" || /rgba\([^)]*,\s*0\)$/.test(c); }
    function skip(e) { return /^(SCRIPT|STYLE|NOSCRIPT|BUTTON|SELECT|OPTION|INPUT|TEMPLATE|A)$/.test(e.tagName) || e.classList.contains("tip") || e.hasAttribute("data-no-export"); }
    function text(node, cs) {
      var s = node.data;
      if (!/\S/.test(s)) return;
      var font = [cs.fontStyle, cs.fontWeight, cs.fontSize, cs.fontFamily].join(" ");
      var asc = measure(font, "x").asc;
      var lines = [], line = null;
      for (var i = 0; i < s.length; i++) {
        range.setStart(node, i); range.setEnd(node, i + 1);
        var rects = range.getClientRects();
        if (!rects.length) continue;
        var b = rects[0];
        if (!line || Math.abs(b.top - line.top) > 1) {
          // A line starts at its first visible character.
          if (/\s/.test(s.charAt(i))) continue;
          line = { top: b.top, left: b.left, text: "" }; lines.push(line);
        }
        line.text += s.charAt(i);
      }
      lines.forEach(function (l) {
        var t = l.text.replace(/\s+/g, " ").trim();
        if (t) items.push({ kind: "text", x: l.left - R.left, y: l.top - R.top + asc, text: t, font: font, style: cs, color: cs.color });
      });
    }
    function walk(e) {
      if (skip(e)) return;
      var cs = getComputedStyle(e);
      if (cs.display === "none" || cs.visibility === "hidden") return;
      var r = e.getBoundingClientRect();
      if (r.width > 0 && r.height > 0) {
        var x = r.left - R.left, y = r.top - R.top, rad = parseFloat(cs.borderTopLeftRadius) || 0;
        if (!transparent(cs.backgroundColor)) items.push({ kind: "rect", x: x, y: y, w: r.width, h: r.height, r: rad, fill: cs.backgroundColor });
        var sides = ["Top", "Right", "Bottom", "Left"].map(function (k) {
          var bw = parseFloat(cs["border" + k + "Width"]) || 0, col = cs["border" + k + "Color"];
          return bw > 0 && cs["border" + k + "Style"] !== "none" && !transparent(col) ? { w: bw, c: col } : null;
        });
        if (sides.every(function (b) { return b && b.w === sides[0].w && b.c === sides[0].c; })) {
          var bw = sides[0].w;
          items.push({ kind: "rect", x: x + bw / 2, y: y + bw / 2, w: r.width - bw, h: r.height - bw, r: rad, stroke: sides[0].c, lw: bw });
        } else {
          if (sides[0]) items.push({ kind: "rect", x: x, y: y, w: r.width, h: sides[0].w, fill: sides[0].c });
          if (sides[1]) items.push({ kind: "rect", x: x + r.width - sides[1].w, y: y, w: sides[1].w, h: r.height, fill: sides[1].c });
          if (sides[2]) items.push({ kind: "rect", x: x, y: y + r.height - sides[2].w, w: r.width, h: sides[2].w, fill: sides[2].c });
          if (sides[3]) items.push({ kind: "rect", x: x, y: y, w: sides[3].w, h: r.height, fill: sides[3].c });
        }
        if (e.tagName === "CANVAS") items.push({ kind: "image", x: x, y: y, w: r.width, h: r.height, canvas: e });
      }
      for (var c = e.firstChild; c; c = c.nextSibling) {
        if (c.nodeType === 3) text(c, cs); else if (c.nodeType === 1) walk(c);
      }
    }
    walk(document.body);
    window.scrollTo(sx, sy);
    return { w: W, h: H, items: items };
  }
  function exportPng(done) {
    var sc = exportScene(), k = DPR;
    var c = document.createElement("canvas");
    c.width = Math.round(sc.w * k); c.height = Math.round(sc.h * k);
    var ctx = c.getContext("2d");
    ctx.setTransform(k, 0, 0, k, 0, 0);
    ctx.fillStyle = "#fff"; ctx.fillRect(0, 0, sc.w, sc.h);
    sc.items.forEach(function (it) {
      if (it.kind === "rect") {
        ctx.beginPath();
        if (it.r && ctx.roundRect) ctx.roundRect(it.x, it.y, it.w, it.h, it.r); else ctx.rect(it.x, it.y, it.w, it.h);
        if (it.fill) { ctx.fillStyle = it.fill; ctx.fill(); }
        if (it.stroke) { ctx.strokeStyle = it.stroke; ctx.lineWidth = it.lw; ctx.stroke(); }
      } else if (it.kind === "image") {
        ctx.drawImage(it.canvas, it.x, it.y, it.w, it.h);
      } else {
        ctx.font = it.font; ctx.fillStyle = it.color; ctx.textAlign = "left"; ctx.textBaseline = "alphabetic";
        ctx.fillText(it.text, it.x, it.y);
      }
    });
    c.toBlob(done, "image/png");
  }
  // SVG: the same scene, boxes and text as SVG elements, each canvas as an embedded PNG
  // (data: address). The SVG namespace is the one the HTML parser gives an <svg> element:
  // the page holds no address.
  function exportSvg() {
    var sc = exportScene();
    var holder = document.createElement("div");
    holder.innerHTML = "<svg></svg>";
    var NS = holder.firstChild.namespaceURI;
    function node(tag, attrs) {
      var e = document.createElementNS(NS, tag);
      for (var k in attrs) e.setAttribute(k, String(attrs[k]));
      return e;
    }
    var svg = node("svg", { width: sc.w, height: sc.h, viewBox: "0 0 " + sc.w + " " + sc.h });
    var title = node("title", {}); title.textContent = document.title; svg.appendChild(title);
    var desc = node("desc", {});
    desc.textContent = "amca view at t = " + (document.body.dataset.t || "") + " s: text and boxes as SVG, each canvas embedded as a PNG image.";
    svg.appendChild(desc);
    svg.appendChild(node("rect", { x: 0, y: 0, width: sc.w, height: sc.h, fill: "#ffffff" }));
    sc.items.forEach(function (it) {
      if (it.kind === "rect") {
        var a = { x: it.x, y: it.y, width: it.w, height: it.h, fill: it.fill || "none" };
        if (it.r) { a.rx = it.r; a.ry = it.r; }
        if (it.stroke) { a.stroke = it.stroke; a["stroke-width"] = it.lw; }
        svg.appendChild(node("rect", a));
      } else if (it.kind === "image") {
        svg.appendChild(node("image", { x: it.x, y: it.y, width: it.w, height: it.h, preserveAspectRatio: "none", href: it.canvas.toDataURL("image/png") }));
      } else {
        var t = node("text", {
          x: it.x.toFixed(2), y: it.y.toFixed(2), fill: it.color, "font-family": it.style.fontFamily,
          "font-size": it.style.fontSize, "font-weight": it.style.fontWeight, "font-style": it.style.fontStyle
        });
        t.textContent = it.text;
        svg.appendChild(t);
      }
    });
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + new XMLSerializer().serializeToString(svg) + "\n";
  }
  function save(name, blob) {
    var url = URL.createObjectURL(blob);
    var a = document.createElement("a");
    a.href = url; a.download = name; a.style.display = "none";
    document.body.appendChild(a);
    a.click();
    setTimeout(function () { URL.revokeObjectURL(url); a.remove(); }, 10000);
  }

  // ------------------------------------------------------------------ sweep
  function sweepPage(data) {
    var cols = data.cols, n = data.n;
    var names = Object.keys(cols);
    var numeric = names.filter(function (k) { return cols[k].some(function (v) { return typeof v === "number"; }) && k !== "run"; });
    var varied = data.varied.filter(function (k) { return numeric.indexOf(k) >= 0; });
    // Text columns among the varied values (a sweep's `variant`): usable as a categorical
    // axis, and written next to each point.
    var categorical = data.varied.filter(function (k) { return numeric.indexOf(k) < 0 && cols[k].some(function (v) { return typeof v === "string" && v !== ""; }); });
    var cats = {};
    categorical.forEach(function (k) {
      var seen = [];
      cols[k].forEach(function (v) { if (seen.indexOf(v) < 0) seen.push(v); });
      cats[k] = seen;
      cols[k + " (index)"] = cols[k].map(function (v) { return seen.indexOf(v); });
    });
    function axisValues(name) { return cats[name] ? cols[name + " (index)"] : cols[name]; }
    var merits = numeric.filter(function (k) { return data.varied.indexOf(k) < 0; });
    var legend = document.getElementById("legend");
    legend.appendChild(el("span", { text: data.title + " · " + n + " runs" }));
    function select(id, label, options, value) {
      var s = el("select", { id: id });
      options.forEach(function (o) { var e = el("option", { value: o, text: o }); if (o === value) e.selected = true; s.appendChild(e); });
      return { box: el("label", {}, [el("span", { text: label + " " }), s]), sel: s };
    }
    var defMerit = merits.indexOf("rms_e") >= 0 ? "rms_e" : merits[0];
    var xs = select("sweep-x", "x:", categorical.concat(numeric), varied[0] || categorical[0] || numeric[0]);
    var ys = select("sweep-y", "y:", categorical.concat(numeric), varied.length > 1 ? varied[1] : defMerit);
    var cs = select("sweep-color", "colour:", merits, defMerit);
    var logBox = el("input", { type: "checkbox", id: "sweep-log" }); logBox.checked = true;
    app.appendChild(el("div", { className: "sweep-controls" }, [xs.box, ys.box, cs.box, el("label", {}, [logBox, el("span", { text: " log colour scale" })])]));
    var canvas = el("canvas", { id: "sweep", className: "sweep" });
    var key = el("div", { id: "sweep-key", className: "readout" });
    app.appendChild(el("div", { className: "card" }, [el("h2", {}, [el("span", { text: "each point is one run: hover for its values, failed runs as ×" })]), canvas, key]));
    var tip = el("div", { className: "tip" });
    document.body.appendChild(tip);
    var RAMP = [[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]];
    function ramp(f) {
      f = Math.max(0, Math.min(1, f)) * (RAMP.length - 1);
      var i = Math.min(RAMP.length - 2, Math.floor(f)), g = f - i, a = RAMP[i], b = RAMP[i + 1];
      return "rgb(" + [0, 1, 2].map(function (k) { return Math.round(a[k] + g * (b[k] - a[k])); }).join(",") + ")";
    }
    var pts = [];
    function draw() {
      var f = fit(canvas), ctx = f.ctx, w = f.w, h = f.h;
      var X = axisValues(xs.sel.value), Y = axisValues(ys.sel.value), C = cols[cs.sel.value], S = cols.status || [];
      var label = categorical.filter(function (k) { return k !== xs.sel.value && k !== ys.sel.value; })[0];
      var useLog = logBox.checked;
      var cv = function (v) { return useLog ? (v > 0 ? Math.log10(v) : NaN) : v; };
      function range(a, tr) {
        var lo = Infinity, hi = -Infinity;
        a.forEach(function (v) { v = tr ? tr(v) : v; if (typeof v === "number" && isFinite(v)) { lo = Math.min(lo, v); hi = Math.max(hi, v); } });
        if (!isFinite(lo)) { lo = 0; hi = 1; }
        if (hi - lo < 1e-12) { lo -= 0.5; hi += 0.5; }
        return [lo, hi];
      }
      var xr = range(X), yr = range(Y), cr = range(C, cv);
      var mx = 0.04 * (xr[1] - xr[0]), my = 0.06 * (yr[1] - yr[0]);
      xr = [xr[0] - mx, xr[1] + mx]; yr = [yr[0] - my, yr[1] + my];
      var xc = cats[xs.sel.value], yc = cats[ys.sel.value];
      var L = yc ? 110 : 70, R = 90, Tp = 12, B = 40;
      var px = function (v) { return L + (v - xr[0]) / (xr[1] - xr[0]) * (w - L - R); };
      var py = function (v) { return Tp + (1 - (v - yr[0]) / (yr[1] - yr[0])) * (h - Tp - B); };
      ctx.fillStyle = "#fff"; ctx.fillRect(0, 0, w, h);
      ctx.strokeStyle = "#eee"; ctx.fillStyle = "#555"; ctx.font = "11px sans-serif";
      var xt = xc ? xc.map(function (_, i) { return i; }) : ticks(xr[0], xr[1], 8);
      var yt = yc ? yc.map(function (_, i) { return i; }) : ticks(yr[0], yr[1], 6);
      xt.forEach(function (v) { ctx.beginPath(); ctx.moveTo(px(v), Tp); ctx.lineTo(px(v), h - B); ctx.stroke(); var s = xc ? String(xc[v]) : tickLabel(v); ctx.fillText(s, px(v) - ctx.measureText(s).width / 2, h - B + 14); });
      yt.forEach(function (v) { ctx.beginPath(); ctx.moveTo(L, py(v)); ctx.lineTo(w - R, py(v)); ctx.stroke(); var s = yc ? String(yc[v]) : tickLabel(v); ctx.fillText(s, L - 6 - ctx.measureText(s).width, py(v) + 4); });
      ctx.strokeStyle = "#999"; ctx.strokeRect(L, Tp, w - L - R, h - Tp - B);
      ctx.fillStyle = "#222"; ctx.font = "12px sans-serif";
      ctx.fillText(xs.sel.value, L + (w - L - R) / 2 - 40, h - 8);
      ctx.save(); ctx.translate(14, Tp + (h - Tp - B) / 2 + 40); ctx.rotate(-Math.PI / 2); ctx.fillText(ys.sel.value, 0, 0); ctx.restore();
      // Marker size: cells of a grid when x and y take few distinct values.
      var ux = {}, uy = {};
      X.forEach(function (v) { ux[v] = 1; }); Y.forEach(function (v) { uy[v] = 1; });
      var nx = Object.keys(ux).length, ny = Object.keys(uy).length;
      var grid = nx * ny <= n * 1.01 && nx > 1 && ny > 1;
      var cw = grid ? Math.max(3, (w - L - R) / nx * 0.9) : 7, ch = grid ? Math.max(3, (h - Tp - B) / ny * 0.9) : 7;
      pts = [];
      for (var i = 0; i < n; i++) {
        var x = X[i], y = Y[i];
        if (typeof x !== "number" || typeof y !== "number" || !isFinite(x) || !isFinite(y)) continue;
        var X0 = px(x), Y0 = py(y), c = cv(C[i]);
        var failed = S[i] && S[i] !== "ok";
        if (failed || !isFinite(c)) {
          ctx.strokeStyle = "#000"; ctx.lineWidth = 1.5;
          ctx.beginPath(); ctx.moveTo(X0 - 4, Y0 - 4); ctx.lineTo(X0 + 4, Y0 + 4); ctx.moveTo(X0 + 4, Y0 - 4); ctx.lineTo(X0 - 4, Y0 + 4); ctx.stroke();
        } else {
          ctx.fillStyle = ramp((c - cr[0]) / (cr[1] - cr[0]));
          if (grid) ctx.fillRect(X0 - cw / 2, Y0 - ch / 2, cw, ch);
          else { ctx.beginPath(); ctx.arc(X0, Y0, 4.5, 0, 2 * Math.PI); ctx.fill(); ctx.strokeStyle = "rgba(0,0,0,0.35)"; ctx.lineWidth = 0.8; ctx.stroke(); }
        }
        pts.push({ i: i, x: X0, y: Y0 });
      }
      if (label && pts.length <= 80) {
        ctx.fillStyle = "#333"; ctx.font = "11px sans-serif";
        pts.forEach(function (p) { ctx.fillText(String(cols[label][p.i]), p.x + 7, p.y + 4); });
      }
      // Colour bar.
      var bx = w - R + 24, bh = h - Tp - B;
      for (var k = 0; k < bh; k++) { ctx.fillStyle = ramp(1 - k / bh); ctx.fillRect(bx, Tp + k, 14, 1); }
      ctx.strokeStyle = "#999"; ctx.strokeRect(bx, Tp, 14, bh);
      ctx.fillStyle = "#333"; ctx.font = "10px sans-serif";
      [0, 0.5, 1].forEach(function (g) {
        var v = cr[0] + g * (cr[1] - cr[0]);
        ctx.fillText(useLog ? tickLabel(Math.pow(10, v)) : tickLabel(v), bx + 17, Tp + (1 - g) * bh + 4);
      });
      key.textContent = "colour: " + cs.sel.value + (useLog ? " (log scale)" : "") + " · " + pts.length + " runs drawn" + (grid ? " as a heat map" : "");
      canvas.dataset.points = String(pts.length);
      canvas.dataset.grid = String(grid);
      document.body.dataset.points = String(pts.length);
    }
    function nearest(ev) {
      var r = canvas.getBoundingClientRect(), x = ev.clientX - r.left, y = ev.clientY - r.top, best = null, bd = 144;
      pts.forEach(function (p) { var d = (p.x - x) * (p.x - x) + (p.y - y) * (p.y - y); if (d < bd) { bd = d; best = p; } });
      return best;
    }
    function showTip(p, cx, cy) {
      if (!p) { tip.style.display = "none"; return; }
      var rows = names.map(function (k) {
        var v = cols[k][p.i];
        var shown = v === null || v === undefined || v === "" ? "—" : typeof v === "number" ? tickLabel(v) : String(v);
        return "<tr><td>" + escapeHtml(k) + "</td><td>" + escapeHtml(shown) + "</td></tr>";
      });
      tip.innerHTML = "<table>" + rows.join("") + "</table>";
      tip.style.display = "block";
      tip.style.left = Math.min(cx + 14, window.innerWidth - 440) + "px";
      tip.style.top = Math.max(4, cy - 20) + "px";
      canvas.dataset.hover = String(p.i);
    }
    function escapeHtml(s) { return s.replace(/[&<>"]/g, function (c) { return { "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" }[c]; }); }
    canvas.addEventListener("mousemove", function (ev) { showTip(nearest(ev), ev.clientX, ev.clientY); });
    canvas.addEventListener("mouseleave", function () { tip.style.display = "none"; });
    [xs.sel, ys.sel, cs.sel, logBox].forEach(function (s) { s.addEventListener("change", draw); });
    window.addEventListener("resize", draw);
    window.viewer = {
      points: function () { return pts.slice(); },
      row: function (i) { var o = {}; names.forEach(function (k) { o[k] = cols[k][i]; }); return o; },
      hover: function (i) { var p = pts.filter(function (q) { return q.i === i; })[0]; var r = canvas.getBoundingClientRect(); if (p) showTip(p, r.left + p.x, r.top + p.y); return !!p; },
      redraw: draw
    };
    draw();
    document.body.dataset.ready = "true";
  }

  if (data.kind === "sweep") sweepPage(data); else runsPage(data);
})();

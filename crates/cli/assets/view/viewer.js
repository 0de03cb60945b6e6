// The amca viewer: one page, no network. Data comes from <script id="amca-data">.
// State for tests: document.body.dataset.{ready,t,q1,q2,y1,y2,yt1,yt2} (the first run),
// data attributes on each canvas, and window.viewer.{seek,play,pause,state}.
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

  if (data.kind === "sweep") sweepPage(data); else runsPage(data);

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
    });
    var state = { t: 0, playing: false, speed: 1, last: null, zoom: "path" };

    // Legend with show/hide.
    var legend = document.getElementById("legend");
    runs.forEach(function (r, k) {
      var cb = el("input", { type: "checkbox", "data-run": String(k) });
      cb.checked = true;
      cb.addEventListener("change", function () { r.visible = cb.checked; redrawStatic(); draw(); });
      var verdict = r.verdict ? (r.verdict.pass ? " · verdict pass" : " · verdict FAIL: " + r.verdict.failed.join(", ")) : "";
      var text = r.label + (r.status && r.status !== "ok" ? " (" + r.status + ")" : "") + verdict +
        (r.meta.from_file ? "" : " · default scenario");
      var label = el("label", {}, [cb, el("span", { className: "swatch", style: "background:" + r.color }), el("span", { text: text })]);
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
    app.appendChild(el("div", { className: "controls" }, [play, speed, scrub, timeOut]));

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
      { id: "plot-error", title: "tracking error Δy (px): axis 1 solid, axis 2 dashed", series: function (r) { return [[r.s.e1, []], [r.s.e2, [6, 4]]]; }, hlines: function () { return []; } },
      { id: "plot-voltage", title: "voltage V (V): joint 2 solid, joint 3 dashed; ±V_max grey", series: function (r) { return [[r.s.u1, []], [r.s.u2, [6, 4]]]; }, hlines: function () { var h = []; runs.forEach(function (r) { if (isFinite(r.meta.v_max)) { h.push(r.meta.v_max, -r.meta.v_max); } }); return h; } },
      { id: "plot-theta", title: "parameter estimates θ̂ (solid) and true θ (dotted), one colour per parameter", theta: true }
    ];
    var plotsBox = el("div", { className: "plots" });
    plotDefs.forEach(function (p) {
      p.canvas = el("canvas", { id: p.id, className: "plot" });
      plotsBox.appendChild(el("div", { className: "card" }, [el("h2", {}, [el("span", { text: p.title })]), p.canvas]));
    });
    app.appendChild(plotsBox);
    app.appendChild(el("p", { className: "note", text: "Series decimated for display (run.csv keeps every step). Keys: space play/pause, ←/→ step 0.1 s. Click or drag a plot to seek." }));

    var THETA_COLORS = ["#332288", "#cc6677", "#117733", "#88ccee", "#ddcc77", "#882255", "#44aa99", "#999933", "#aa4499", "#000000", "#e66101", "#5a5a5a"];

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
      ctx.fillStyle = "#6b6b70"; ctx.font = "11px sans-serif";
      ctx.fillText("grid 0.1 m · gravity ↓", 6, h - 6);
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
        info.push(r.label + ": q1 = " + fmt(q1, 4) + " rad, q2 = " + fmt(q2, 4) + " rad");
      });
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

    function imageMap(w, h) {
      var s = Math.min(w / (IB[2] - IB[0]), h / (IB[3] - IB[1]));
      var ox = (w - s * (IB[2] - IB[0])) / 2, oy = (h - s * (IB[3] - IB[1])) / 2;
      return { s: s, x: function (u) { return ox + (u - IB[0]) * s; }, y: function (v) { return oy + (v - IB[1]) * s; } };
    }

    function drawImage() {
      var f = fit(img), ctx = f.ctx, w = f.w, h = f.h, M = imageMap(w, h);
      state.imgMap = M;
      ctx.fillStyle = "#202024"; ctx.fillRect(0, 0, w, h);
      // Sensor area brighter; pixel grid ticks.
      var r0 = runs[0].meta;
      ctx.fillStyle = "#2c2c32";
      ctx.fillRect(M.x(0), M.y(0), r0.res[0] * M.s, r0.res[1] * M.s);
      ctx.strokeStyle = "#8a8a95"; ctx.lineWidth = 1;
      ctx.strokeRect(M.x(0), M.y(0), r0.res[0] * M.s, r0.res[1] * M.s);
      ctx.strokeStyle = "rgba(255,255,255,0.07)";
      var tu = ticks(IB[0], IB[2], 8), tv = ticks(IB[1], IB[3], 8);
      tu.forEach(function (u) { ctx.beginPath(); ctx.moveTo(M.x(u), 0); ctx.lineTo(M.x(u), h); ctx.stroke(); });
      tv.forEach(function (v) { ctx.beginPath(); ctx.moveTo(0, M.y(v)); ctx.lineTo(w, M.y(v)); ctx.stroke(); });
      ctx.fillStyle = "#b0b0ba"; ctx.font = "11px sans-serif";
      tu.forEach(function (u) { ctx.fillText(tickLabel(u), M.x(u) + 2, h - 4); });
      tv.forEach(function (v) { ctx.fillText(tickLabel(v), 3, M.y(v) - 2); });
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
      ctx.fillStyle = "#d0d0d8"; ctx.font = "11px sans-serif";
      ctx.fillText("● target now   ◯ yellow: last frame   + y_d   ◯ white: y_f   · frames", 8, 14);
      imgRead.textContent = info.join(" · ");
    }

    // Time plots: static layer cached, cursor drawn on top.
    var PAD = { l: 56, r: 12, t: 8, b: 22 };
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
    function renderPlot(p) {
      var f = fit(p.canvas), w = f.w, h = f.h;
      var off = p.off || (p.off = document.createElement("canvas"));
      off.width = w * DPR; off.height = h * DPR;
      var ctx = off.getContext("2d"); ctx.setTransform(DPR, 0, 0, DPR, 0, 0);
      ctx.fillStyle = "#fff"; ctx.fillRect(0, 0, w, h);
      var yr = plotRange(p);
      var X = function (t) { return PAD.l + (t / T) * (w - PAD.l - PAD.r); };
      var Y = function (v) { return PAD.t + (1 - (v - yr[0]) / (yr[1] - yr[0])) * (h - PAD.t - PAD.b); };
      p.X = X; p.w = w; p.h = h;
      ctx.strokeStyle = "#ececec"; ctx.lineWidth = 1; ctx.fillStyle = "#555"; ctx.font = "11px sans-serif";
      ticks(0, T, 10).forEach(function (t) { ctx.beginPath(); ctx.moveTo(X(t), PAD.t); ctx.lineTo(X(t), h - PAD.b); ctx.stroke(); ctx.fillText(tickLabel(t), X(t) - 4, h - 6); });
      ticks(yr[0], yr[1], 5).forEach(function (v) { ctx.beginPath(); ctx.moveTo(PAD.l, Y(v)); ctx.lineTo(w - PAD.r, Y(v)); ctx.stroke(); var s = tickLabel(v); ctx.fillText(s, PAD.l - 6 - ctx.measureText(s).width, Y(v) + 4); });
      ctx.fillText("t (s)", w - PAD.r - 24, h - 6);
      ctx.strokeStyle = "#999"; ctx.strokeRect(PAD.l, PAD.t, w - PAD.l - PAD.r, h - PAD.t - PAD.b);
      ctx.save(); ctx.beginPath(); ctx.rect(PAD.l, PAD.t, w - PAD.l - PAD.r, h - PAD.t - PAD.b); ctx.clip();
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
        var dashes = [[], [7, 4], [2, 3]];
        runs.forEach(function (r, k) {
          if (!r.visible) return;
          r.th.forEach(function (c, j) { line(r.s.t, c, THETA_COLORS[j % THETA_COLORS.length], dashes[k % 3], 1.5); });
        });
        var r0 = runs[0];
        r0.true_theta.forEach(function (v, j) { line([0, T], [v, v], THETA_COLORS[j % THETA_COLORS.length], [1, 3], 1); });
        ctx.restore(); ctx.save();
        // Parameter key.
        var x = PAD.l + 8;
        ctx.font = "11px sans-serif";
        r0.th.forEach(function (c, j) {
          ctx.fillStyle = THETA_COLORS[j % THETA_COLORS.length];
          var s = "θ" + (j + 1);
          ctx.fillText(s, x, PAD.t + 12); x += ctx.measureText(s).width + 8;
        });
      }
      ctx.restore();
      p.canvas.dataset.lines = String(runs.filter(function (r) { return r.visible; }).length);
    }
    function drawPlot(p) {
      var f = fit(p.canvas), ctx = f.ctx;
      if (!p.off || p.w !== f.w || p.h !== f.h) renderPlot(p);
      ctx.setTransform(1, 0, 0, 1, 0, 0);
      ctx.drawImage(p.off, 0, 0);
      ctx.setTransform(DPR, 0, 0, DPR, 0, 0);
      var x = p.X(state.t);
      ctx.strokeStyle = "#e0245e"; ctx.lineWidth = 1.5;
      ctx.beginPath(); ctx.moveTo(x, PAD.t); ctx.lineTo(x, p.h - PAD.b); ctx.stroke();
      p.canvas.dataset.cursorX = x.toFixed(2);
      // Values at the cursor, first run.
      var r = runs[0];
      if (!p.theta && r.visible) {
        var vals = p.series(r).map(function (sd) { return fmt(sample(r.s.t, sd[0], state.t), 3); });
        ctx.fillStyle = "#333"; ctx.font = "11px sans-serif";
        ctx.fillText(vals.join(" / "), Math.min(x + 6, p.w - PAD.r - 110), PAD.t + 24);
      }
    }
    function redrawStatic() { plotDefs.forEach(function (p) { p.off = null; }); }
    function seekFromPlot(p, ev) {
      var rect = p.canvas.getBoundingClientRect();
      var x = ev.clientX - rect.left;
      seek(((x - PAD.l) / (rect.width - PAD.l - PAD.r)) * T);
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

    window.viewer = {
      seek: seek,
      play: playFn,
      pause: pause,
      duration: T,
      // Where a point of the plane (m) / of the image (px) is drawn, in CSS px of the canvas.
      armToCanvas: function (x, y) { var M = state.armMap; return [M.x(x), M.y(y)]; },
      imageToCanvas: function (u, v) { var M = state.imgMap; return [M.x(u), M.y(v)]; },
      state: function () {
        return {
          t: state.t, playing: state.playing, speed: state.speed,
          runs: runs.map(function (r) {
            var s = r.s, t = state.t;
            return {
              label: r.label, q1: sample(s.t, s.q1, t), q2: sample(s.t, s.q2, t),
              y1: sample(s.t, s.y1, t, true), y2: sample(s.t, s.y2, t, true),
              yt1: sample(s.t, s.yt1, t), yt2: sample(s.t, s.yt2, t),
              yd1: sample(s.t, s.yd1, t), yd2: sample(s.t, s.yd2, t)
            };
          })
        };
      }
    };
    draw();
    document.body.dataset.drawMs = (performance.now() - T0).toFixed(1);
    document.body.dataset.ready = "true";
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
})();

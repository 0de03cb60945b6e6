// The `amca view` pages in Debian's chromium, driven by playwright-core.
// Run by tests/browser/run.sh, which builds the pages and sets:
//   AMCA_PAGE, AMCA_RUN_CSV      the paper run's page and its run.csv
//   AMCA_TWO_PAGE                the paper and ideal-camera runs on one page
//   AMCA_SWEEP_PAGE, AMCA_SWEEP_CSV  the calibration sweep's page and its runs.csv
//   AMCA_HOSTILE_PAGE            two runs in folders named "{{DATA}}<img src=x onerror=…>"
//                                and "<!--<script>"
//   AMCA_VERDICT_PAGE, AMCA_TIGHT_DIR  the paper run and the same held to a 0.01 px
//                                tolerance (its verdict fails), and the latter's folder
//   AMCA_SHOTS                   where screenshots go (target/browser)
//   AMCA_CHROMIUM                the browser (/usr/bin/chromium)
import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import { pathToFileURL } from "node:url";
import { chromium } from "playwright-core";

const env = (k) => {
  const v = process.env[k];
  if (!v) throw new Error(`${k} is not set: run tests/browser/run.sh`);
  return v;
};
const PAGE = env("AMCA_PAGE");
const RUN_CSV = env("AMCA_RUN_CSV");
const TWO_PAGE = env("AMCA_TWO_PAGE");
const SWEEP_PAGE = env("AMCA_SWEEP_PAGE");
const SWEEP_CSV = env("AMCA_SWEEP_CSV");
const SHOTS = env("AMCA_SHOTS");
const HOSTILE_PAGE = env("AMCA_HOSTILE_PAGE");
const VERDICT_PAGE = env("AMCA_VERDICT_PAGE");
const TIGHT_DIR = env("AMCA_TIGHT_DIR");
const PAPER_DIR = path.dirname(RUN_CSV);
const STEP = 30_000; // ms, the limit of every single browser step

// Tolerances of the 5 s check. The page keeps every 4th..5th step of the run (2 500 of
// 10 001) with 7 significant digits and interpolates linearly between kept samples; at
// t = 5 s the arm is settled (|q̇| < 0.01 rad/s), so interpolation and rounding errors are
// below 1e-5 rad and 1e-3 px. The bounds leave a factor of 10.
const Q_TOL = 1e-4; // rad
const Y_TOL = 0.01; // px
const PX_TOL = 0.75; // CSS px, where a drawn point lands against the page's own map

function readCsv(file) {
  const lines = fs.readFileSync(file, "utf8").trim().split("\n");
  const names = lines[0].split(",");
  const rows = lines.slice(1).map((l) => l.split(","));
  const col = (n) => {
    const k = names.indexOf(n);
    assert.ok(k >= 0, `${file} has no column ${n}`);
    return rows.map((r) => r[k]);
  };
  return { names, rows, col };
}

let context;
let userDir;

before(async () => {
  userDir = fs.mkdtempSync(path.join(os.tmpdir(), "amca-chromium-"));
  context = await chromium.launchPersistentContext(userDir, {
    executablePath: env("AMCA_CHROMIUM"),
    headless: true,
    args: [
      "--headless",
      "--no-sandbox",
      "--disable-background-networking",
      "--disable-component-update",
      "--disable-sync",
      "--no-first-run",
      "--disable-gpu",
    ],
    viewport: { width: 1400, height: 1300 },
    deviceScaleFactor: 1,
    timeout: STEP,
  });
  context.setDefaultTimeout(STEP);
  fs.mkdirSync(SHOTS, { recursive: true });
});

after(async () => {
  if (context) await context.close();
  if (userDir) fs.rmSync(userDir, { recursive: true, force: true });
});

// Opens a page, recording console errors, page errors and any request that is not
// file:// (the page must work offline).
async function open(file, hash = "") {
  const page = await context.newPage();
  const errors = [];
  const network = [];
  page.on("console", (m) => {
    if (m.type() === "error") errors.push(m.text());
  });
  page.on("pageerror", (e) => errors.push(String(e)));
  await page.route("**/*", (route) => {
    const url = route.request().url();
    if (url.startsWith("file://")) return route.continue();
    network.push(url);
    return route.abort();
  });
  const t0 = Date.now();
  await page.goto(pathToFileURL(file).href + hash, { waitUntil: "load", timeout: STEP });
  await page.waitForSelector("body[data-ready=true]", { timeout: STEP });
  const loadMs = Date.now() - t0;
  return { page, errors, network, loadMs };
}

// Share of a canvas' pixels that differ from its most common colour.
async function inkShare(page, selector) {
  return page.evaluate((sel) => {
    const c = document.querySelector(sel);
    const d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
    const counts = new Map();
    for (let i = 0; i < d.length; i += 4 * 7) {
      const k = (d[i] << 24) | (d[i + 1] << 16) | (d[i + 2] << 8) | d[i + 3];
      counts.set(k, (counts.get(k) || 0) + 1);
    }
    let total = 0, top = 0;
    for (const v of counts.values()) {
      total += v;
      top = Math.max(top, v);
    }
    return { share: 1 - top / total, colours: counts.size };
  }, selector);
}

// The RGBA of a canvas pixel at CSS coordinates.
async function pixel(page, selector, x, y) {
  return page.evaluate(
    ([sel, x, y]) => {
      const c = document.querySelector(sel);
      const r = c.width / c.getBoundingClientRect().width;
      return Array.from(c.getContext("2d").getImageData(Math.round(x * r), Math.round(y * r), 1, 1).data);
    },
    [selector, x, y],
  );
}

const hex = (h) => [1, 3, 5].map((k) => parseInt(h.slice(k, k + 2), 16));
const close = (a, b, tol) => a.slice(0, 3).every((v, k) => Math.abs(v - b[k]) <= tol);

test("the paper run's page weighs at most 5 MB, works offline and logs no error", async () => {
  const bytes = fs.statSync(PAGE).size;
  assert.ok(bytes <= 5 * 1024 * 1024, `page is ${bytes} bytes`);
  const { page, errors, network, loadMs } = await open(PAGE);
  const timing = await page.evaluate(() => {
    const nav = performance.getEntriesByType("navigation")[0];
    return { script: Number(document.body.dataset.drawMs), domContentLoaded: nav ? nav.domContentLoadedEventEnd : NaN };
  });
  // Reported, not asserted (no timed assertions): the budget is one second.
  console.log(`# page ${(bytes / 1e6).toFixed(2)} MB; DOMContentLoaded at ${timing.domContentLoaded.toFixed(0)} ms, ` +
    `parse + first draw ${timing.script} ms, goto to ready ${loadMs} ms`);
  assert.deepEqual(errors, []);
  assert.deepEqual(network, []);
  const html = fs.readFileSync(PAGE, "utf8");
  assert.ok(!/<script[^>]+src=|<link[^>]+href=/i.test(html), "external script or style");
  await page.close();
});

test("every canvas is drawn", async () => {
  const { page, errors } = await open(PAGE);
  for (const sel of ["#arm", "#image", "#plot-error", "#plot-voltage", "#plot-theta"]) {
    const { share, colours } = await inkShare(page, sel);
    assert.ok(share > 0.01 && colours > 5, `${sel} looks blank: ${share} of pixels, ${colours} colours`);
  }
  assert.deepEqual(errors, []);
  await page.close();
});

test("scrubbing to t = 5 s shows the arm at q(5 s) and the image marker at y(5 s) of run.csv", async () => {
  const csv = readCsv(RUN_CSV);
  const t = csv.col("t").map(Number);
  const k = t.findIndex((v) => Math.abs(v - 5) < 1e-9);
  assert.ok(k > 0, "run.csv has no row at t = 5 s");
  const want = {};
  for (const n of ["q1", "q2", "y1", "y2", "yt1", "yt2"]) want[n] = Number(csv.col(n)[k]);

  const { page, errors } = await open(PAGE);
  // Drag the slider: set its value and fire `input`, as a user's scrub does.
  await page.$eval("#scrub", (el) => {
    el.value = "5";
    el.dispatchEvent(new Event("input", { bubbles: true }));
  });
  const d = await page.evaluate(() => ({ ...document.body.dataset }));
  assert.equal(Number(d.t), 5);
  assert.ok(Math.abs(Number(d.q1) - want.q1) <= Q_TOL, `q1 ${d.q1} vs ${want.q1}`);
  assert.ok(Math.abs(Number(d.q2) - want.q2) <= Q_TOL, `q2 ${d.q2} vs ${want.q2}`);
  assert.ok(Math.abs(Number(d.y1) - want.y1) <= Y_TOL, `y1 ${d.y1} vs ${want.y1}`);
  assert.ok(Math.abs(Number(d.y2) - want.y2) <= Y_TOL, `y2 ${d.y2} vs ${want.y2}`);
  assert.ok(Math.abs(Number(d.yt1) - want.yt1) <= Y_TOL, `yt1 ${d.yt1} vs ${want.yt1}`);
  assert.ok(Math.abs(Number(d.yt2) - want.yt2) <= Y_TOL, `yt2 ${d.yt2} vs ${want.yt2}`);

  // The arm is drawn there: the tip computed here from run.csv's q(5 s) and the link
  // lengths (f_R of spec (2)) is where the page drew it, and that pixel is the target disc.
  const run = await page.evaluate(() => JSON.parse(document.getElementById("amca-data").textContent).runs[0]);
  const [l1, l2] = run.meta.l;
  const tip = [
    l1 * Math.cos(want.q1) + l2 * Math.cos(want.q1 + want.q2),
    l1 * Math.sin(want.q1) + l2 * Math.sin(want.q1 + want.q2),
  ];
  const [tx, ty] = await page.evaluate(([x, y]) => window.viewer.armToCanvas(x, y), tip);
  const arm = await page.$eval("#arm", (c) => ({ ...c.dataset }));
  assert.ok(Math.abs(Number(arm.tipX) - tx) <= PX_TOL && Math.abs(Number(arm.tipY) - ty) <= PX_TOL,
    `tip drawn at (${arm.tipX}, ${arm.tipY}), expected (${tx}, ${ty})`);
  const disc = await pixel(page, "#arm", tx, ty);
  assert.ok(close(disc, [242, 242, 242], 24), `target disc pixel ${disc}`);
  // The elbow too.
  const [ex, ey] = await page.evaluate(([x, y]) => window.viewer.armToCanvas(x, y),
    [l1 * Math.cos(want.q1), l1 * Math.sin(want.q1)]);
  assert.ok(Math.abs(Number(arm.elbowX) - ex) <= PX_TOL && Math.abs(Number(arm.elbowY) - ey) <= PX_TOL);

  // The image marker: the true projection y(5 s) of run.csv, drawn in the run's colour.
  const [mx, my] = await page.evaluate(([u, v]) => window.viewer.imageToCanvas(u, v), [want.yt1, want.yt2]);
  const img = await page.$eval("#image", (c) => ({ ...c.dataset }));
  assert.ok(Math.abs(Number(img.markerX) - mx) <= PX_TOL && Math.abs(Number(img.markerY) - my) <= PX_TOL,
    `marker at (${img.markerX}, ${img.markerY}), expected (${mx}, ${my})`);
  const m = await pixel(page, "#image", mx, my);
  assert.ok(close(m, hex(run.color), 24), `marker pixel ${m}, run colour ${run.color}`);
  // Frame instants shown by 5 s: the received image changes once per 33 Hz frame (5 s ×
  // 33 Hz = 165 changes); a frame identical to the previous one is not a change, so fewer
  // may be seen, never more.
  const frames = Number(img.frames);
  const due = 5 * run.meta.frame_rate;
  assert.ok(frames <= due + 1 && frames >= 0.8 * due, `${frames} frames by 5 s, ${due} due`);

  await page.screenshot({ path: path.join(SHOTS, "paper-5s.png"), fullPage: true });
  assert.deepEqual(errors, []);
  await page.close();
});

test("play advances time and pause stops it; viewer.seek clamps", async () => {
  const { page, errors } = await open(PAGE);
  await page.selectOption("#speed", "4");
  await page.click("#play");
  await page.waitForFunction(() => Number(document.body.dataset.t) > 0.2, null, { timeout: STEP });
  await page.click("#play");
  assert.equal(await page.evaluate(() => document.body.dataset.playing), "false");
  const t1 = await page.evaluate(() => Number(document.body.dataset.t));
  // Two animation frames later, time has not moved.
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
  assert.equal(await page.evaluate(() => Number(document.body.dataset.t)), t1);
  assert.equal(await page.evaluate(() => window.viewer.seek(1e9)), await page.evaluate(() => window.viewer.duration));
  assert.equal(await page.evaluate(() => window.viewer.seek(-3)), 0);
  assert.deepEqual(errors, []);
  await page.close();
});

test("a sweep folder's page draws a point per run and shows a run's values", async () => {
  const csv = readCsv(SWEEP_CSV);
  const { page, errors } = await open(SWEEP_PAGE);
  const points = Number(await page.evaluate(() => document.body.dataset.points));
  assert.equal(points, csv.rows.length);
  const { share } = await inkShare(page, "#sweep");
  assert.ok(share > 0.05, `sweep canvas looks blank (${share})`);
  // Hovering run 0 shows its row, values as in runs.csv.
  assert.equal(await page.evaluate(() => window.viewer.hover(0)), true);
  const tip = await page.textContent(".tip");
  assert.ok(tip.includes("calibration.phi_error"), tip);
  const rms = Number(csv.col("rms_e")[0]);
  const row = await page.evaluate(() => window.viewer.row(0));
  assert.ok(Math.abs(row.rms_e - rms) <= 1e-6 * Math.max(1, rms), `${row.rms_e} vs ${rms}`);
  await page.screenshot({ path: path.join(SHOTS, "sweep.png"), fullPage: true });
  assert.deepEqual(errors, []);
  await page.close();
});

test("two runs overlaid: both arms drawn, each can be hidden", async () => {
  const { page, errors } = await open(TWO_PAGE);
  const boxes = await page.$$("#legend input[type=checkbox]");
  assert.equal(boxes.length, 2);
  await page.evaluate(() => window.viewer.seek(1.5));
  const st = await page.evaluate(() => window.viewer.state());
  assert.equal(st.runs.length, 2);
  const data = await page.evaluate(() => JSON.parse(document.getElementById("amca-data").textContent).runs);
  // The second run's elbow, where the page draws it, is in that run's colour (its link
  // passes through the elbow; the joint circle is white with a dark rim, so sample on the
  // link just past the joint).
  const r = st.runs[1];
  const [l1, l2] = data[1].meta.l;
  const elbow = [l1 * Math.cos(r.q1), l1 * Math.sin(r.q1)];
  const mid = [elbow[0] + 0.5 * l2 * Math.cos(r.q1 + r.q2), elbow[1] + 0.5 * l2 * Math.sin(r.q1 + r.q2)];
  const [mx, my] = await page.evaluate(([x, y]) => window.viewer.armToCanvas(x, y), mid);
  const before = await pixel(page, "#arm", mx, my);
  assert.ok(before[3] > 200, `link 2 of run 2 not drawn at (${mx}, ${my}): ${before}`);
  await page.screenshot({ path: path.join(SHOTS, "two-runs.png"), fullPage: true });
  // Hide run 2: its link is gone from the arm view unless run 1 covers the same pixel.
  await boxes[1].uncheck();
  const after = await pixel(page, "#arm", mx, my);
  const r1 = st.runs[0];
  const covered = Math.hypot(r1.q1 - r.q1, r1.q2 - r.q2) < 0.01;
  if (!covered) assert.notDeepEqual(after, before);
  assert.deepEqual(errors, []);
  await page.close();
});

test("run names that hold markup, a placeholder or a comment opener stay text: no script runs, the page works", async () => {
  const { page, errors, network } = await open(HOSTILE_PAGE);
  assert.deepEqual(errors, [], `page errors: ${errors.join("; ")}`);
  assert.deepEqual(network, []);
  assert.equal(await page.evaluate(() => window.__pwned), undefined, "the onerror handler ran");
  assert.equal(await page.locator("img").count(), 0, "an <img> element was made from a name");
  const title = await page.title();
  assert.ok(title.includes("{{DATA}}<img src=x onerror=window.__pwned=1>"), `title: ${title}`);
  const text = await page.evaluate(() => document.body.innerText);
  assert.ok(text.includes("<!--<script>"), "the second run's name is shown as text");
  const ink = await inkShare(page, "canvas");
  assert.ok(ink.share > 0.01, "the plots are drawn");
  await page.screenshot({ path: path.join(SHOTS, "hostile-names.png") });
  await page.close();
});

// ---------------------------------------------------------------- issue #24's findings

const summaryOf = (dir) => JSON.parse(fs.readFileSync(path.join(dir, "summary.json"), "utf8"));
// A parameter's name with a hat (its estimate), as the θ̂ panel labels it.
const hat = (name) => name.charAt(0) + "\u0302" + name.slice(1);
const overlaps = (a, b) => a.x0 < b.x1 && b.x0 < a.x1 && a.y0 < b.y1 && b.y0 < a.y1;
const CANVASES = ["arm", "image", "plot-error", "plot-voltage", "plot-theta"];

// Every pair of boxes apart, every box inside the canvas; returns a description of the
// first problem, or "".
function layoutProblem(id, L) {
  const { labels } = L;
  for (const b of labels) {
    if (b.x0 < -0.01 || b.y0 < -0.01 || b.x1 > L.w + 0.01 || b.y1 > L.h + 0.01) {
      return `${id}: "${b.text}" leaves the ${L.w}×${L.h} canvas: ${JSON.stringify(b)}`;
    }
  }
  for (let i = 0; i < labels.length; i++) {
    for (let j = i + 1; j < labels.length; j++) {
      if (overlaps(labels[i], labels[j])) {
        return `${id}: "${labels[i].text}" overlaps "${labels[j].text}": ${JSON.stringify([labels[i], labels[j]])}`;
      }
    }
  }
  if (L.plot) {
    for (const b of labels) {
      if (overlaps(b, L.plot)) return `${id}: "${b.text}" is over the plot area ${JSON.stringify(L.plot)}`;
    }
  }
  return "";
}

async function resize(page, width) {
  const before = await page.evaluate(() => window.viewer.layout("plot-error").w);
  await page.setViewportSize({ width, height: 1300 });
  await page.waitForFunction((w) => window.viewer.layout("plot-error").w !== w, before, { timeout: STEP });
}

test("the cursor readout names the run each value belongs to when several runs are shown", async () => {
  const { page, errors } = await open(TWO_PAGE);
  await page.evaluate(() => window.viewer.seek(5));
  const st = await page.evaluate(() => window.viewer.state());
  const labels = st.runs.map((r) => r.label);
  assert.deepEqual(labels, ["paper", "ideal"]);
  // In the plot, next to the cursor: one line per run, named, inside the plot area.
  for (const [id, a, b] of [["plot-error", "e1", "e2"], ["plot-voltage", "u1", "u2"]]) {
    const L = await page.evaluate((id) => window.viewer.layout(id), id);
    assert.equal(L.cursor.length, 2, `${id}: ${JSON.stringify(L.cursor)}`);
    L.cursor.forEach((c, k) => {
      const r = st.runs[k];
      assert.equal(c.text, `${r.label}: ${r[a].toFixed(3)} / ${r[b].toFixed(3)}`);
      assert.ok(c.x0 >= L.plot.x0 && c.x1 <= L.plot.x1 && c.y0 >= L.plot.y0 && c.y1 <= L.plot.y1, `${id} readout outside the plot`);
    });
    // Under the plot: each run's name, the series' names and units.
    const text = await page.textContent(`#${id}-readout`);
    for (const r of st.runs) {
      const want = id === "plot-error"
        ? `${r.label}: Δy1 = ${r.e1.toFixed(3)} px, Δy2 = ${r.e2.toFixed(3)} px`
        : `${r.label}: V(q1) = ${r.u1.toFixed(3)} V, V(q2) = ${r.u2.toFixed(3)} V`;
      assert.ok(text.includes(want), `${id} readout "${text}" lacks "${want}"`);
    }
  }
  // Hiding a run takes its line out of the readout.
  await (await page.$$("#legend input[type=checkbox]"))[1].uncheck();
  const L = await page.evaluate(() => window.viewer.layout("plot-error"));
  assert.equal(L.cursor.length, 1);
  assert.ok(L.cursor[0].text.startsWith("paper: "));
  assert.ok(!(await page.textContent("#plot-error-readout")).includes("ideal"));
  assert.deepEqual(errors, []);
  await page.close();
});

test("the θ̂ panel names each parameter as summary.json does and its style key is the one drawn", async () => {
  const params = summaryOf(PAPER_DIR).parameters;
  assert.equal(params.length, 8);
  const { page, errors } = await open(TWO_PAGE);
  const L = await page.evaluate(() => window.viewer.layout("plot-theta"));
  const keys = L.labels.filter((b) => b.kind === "key");
  // One colour per parameter, named θ̂1 … θ̂8 from summary.json's parameters.
  const names = keys.filter((b) => b.param !== null).map((b) => b.text);
  assert.deepEqual(names, params.map((p) => hat(p.name)));
  assert.deepEqual(names.slice(0, 2), ["θ\u03021", "θ\u03022"]);
  // The style of each run: the first solid, the second dashed, the true θ dotted; and
  // every line drawn for a run has its key's style.
  const runKeys = keys.filter((b) => b.run !== null);
  assert.deepEqual(runKeys.map((b) => b.text), ["θ̂ paper", "θ̂ ideal"]);
  assert.deepEqual(runKeys[0].dash, []);
  assert.ok(runKeys[1].dash.length > 0, "the second run's key is not dashed");
  const truth = keys.find((b) => b.text === "true θ");
  assert.ok(truth && truth.dash.length > 0);
  for (const line of L.lines) {
    const want = line.what === "truth" ? truth.dash : runKeys.find((b) => b.run === line.run).dash;
    assert.deepEqual(line.dash, want, `line ${JSON.stringify(line)}`);
  }
  assert.equal(L.lines.filter((l) => l.what === "estimate").length, 16);
  const dashes = [runKeys[0].dash, runKeys[1].dash, truth.dash].map(String);
  assert.equal(new Set(dashes).size, 3, `styles not distinct: ${dashes.join(" | ")}`);
  // The panel's title claims no style the key contradicts.
  const title = await page.textContent("#plot-theta-readout >> xpath=.. >> h2");
  assert.ok(!/θ̂ \(solid\)/.test(title), title);
  // The table under it: name, unit and meaning from summary.json, θ̂ at the cursor.
  await page.evaluate(() => window.viewer.seek(5));
  const rows = await page.$$eval("#plot-theta-readout tbody tr", (trs) => trs.map((tr) => Array.from(tr.cells, (c) => c.textContent)));
  assert.equal(rows.length, 8);
  rows.forEach((cells, j) => {
    assert.equal(cells[1], params[j].name);
    assert.equal(cells[2], params[j].unit);
    assert.equal(cells[3], params[j].what);
    assert.ok(cells[4] !== "" && cells[4] !== "—", `θ̂${j + 1} at the cursor: ${cells[4]}`);
  });
  await page.locator("#plot-theta").screenshot({ path: path.join(SHOTS, "theta-key.png") });
  assert.deepEqual(errors, []);
  await page.close();
});

test("no label on a canvas overlaps another, at a wide and a narrow window: t (s) clears the last tick", async () => {
  for (const file of [PAGE, TWO_PAGE]) {
    const { page, errors } = await open(file);
    for (const width of [1400, 700]) {
      if (width !== 1400) await resize(page, width);
      for (const t of [0, 1.5, 10]) {
        await page.evaluate((t) => window.viewer.seek(t), t);
        for (const id of CANVASES) {
          const L = await page.evaluate((id) => window.viewer.layout(id), id);
          assert.equal(layoutProblem(id, L), "", `${path.basename(file)} at ${width} px, t = ${t}`);
        }
      }
      for (const id of ["plot-error", "plot-voltage", "plot-theta"]) {
        const L = await page.evaluate((id) => window.viewer.layout(id), id);
        const xs = L.labels.filter((b) => b.kind === "x");
        const title = L.labels.find((b) => b.kind === "title");
        assert.ok(title, `${id}: no axis title`);
        assert.equal(xs[xs.length - 1].text, "10", `${id}: the last tick is ${xs[xs.length - 1].text}`);
        assert.ok(title.x0 >= xs[xs.length - 1].x1 + 4, `${id}: "t (s)" at ${title.x0}, the "10" ends at ${xs[xs.length - 1].x1}`);
        assert.ok(xs.length >= 5, `${id}: ${xs.length} x labels at ${width} px`);
        // The key, above the plot area.
        for (const k of L.labels.filter((b) => b.kind === "key")) assert.ok(k.y1 <= L.plot.y0, `${id}: key "${k.text}" in the plot`);
      }
      await page.locator("#plot-error").screenshot({ path: path.join(SHOTS, `${path.basename(file, ".html")}-error-${width}.png`) });
    }
    // The layout arithmetic itself, at sizes the window does not give.
    for (const [w, h] of [[260, 120], [380, 170], [640, 220], [1800, 170]]) {
      for (const key of [false, true]) {
        const L = await page.evaluate(([w, h, key]) => ({ ...window.viewer.layoutTimePlot(w, h, 10, [-1.5, 17.5], key), w, h }), [w, h, key]);
        assert.equal(layoutProblem(`layoutTimePlot(${w}, ${h}${key ? ", key" : ""})`, L), "");
        assert.ok(L.labels.filter((b) => b.kind === "x").length >= 2, `${w}×${h}: fewer than 2 x labels`);
        if (key) assert.equal(L.labels.filter((b) => b.kind === "key").length, (file === PAGE ? 10 : 11), `${w}×${h}: a key entry was dropped`);
      }
    }
    assert.deepEqual(errors, []);
    await page.close();
  }
});

test("the image panel's ticks span its whole axes and no marker sits on a tick label", async () => {
  const { page, errors } = await open(TWO_PAGE);
  for (const zoom of ["path", "sensor"]) {
    if (zoom === "sensor") await page.click("#zoom");
    for (const t of [0, 0.5, 1.5, 3, 10]) {
      await page.evaluate((t) => window.viewer.seek(t), t);
      const L = await page.evaluate(() => window.viewer.layout("image"));
      assert.equal(layoutProblem("image", L), "", `${zoom}, t = ${t}`);
      for (const [ticks, range, kind] of [[L.uTicks, L.uRange, "u"], [L.vTicks, L.vRange, "v"]]) {
        const step = ticks[1] - ticks[0];
        assert.ok(ticks.length >= 3, `${kind}: ${ticks.length} ticks`);
        assert.ok(ticks[0] >= range[0] - 1e-9 && ticks[0] - range[0] < step + 1e-9, `${kind} ticks start at ${ticks[0]}, the axis at ${range[0]}`);
        const last = ticks[ticks.length - 1];
        assert.ok(last <= range[1] + 1e-9 && range[1] - last < step + 1e-9, `${kind} ticks end at ${last}, the axis at ${range[1]}`);
        // Labelled along the whole axis: the first and last labels within two steps of
        // the ends (a label too close to a corner may give way).
        const lab = L.labels.filter((b) => b.kind === kind).map((b) => Number(b.text));
        assert.ok(lab.length >= 3, `${kind}: ${lab.length} labels`);
        assert.ok(Math.min(...lab) - range[0] < 2 * step && range[1] - Math.max(...lab) < 2 * step, `${kind} labels ${lab} on ${range}`);
      }
      // Nothing of the image is painted over a label: inside every label's box, only the
      // panel's grey background and the label's own grey ink (no white y_d cross or path,
      // no run colour, no yellow frame ring). The probe does see markers: around the
      // first run's target disc it finds its colour.
      const img = await page.$eval("#image", (c) => ({ ...c.dataset }));
      const [mx, my] = [Number(img.markerX), Number(img.markerY)];
      const probe = (b) => page.evaluate((b) => {
        const c = document.getElementById("image");
        const k = c.width / c.getBoundingClientRect().width;
        const x0 = Math.floor(b.x0 * k), y0 = Math.floor(b.y0 * k);
        const w = Math.max(1, Math.ceil((b.x1 - b.x0) * k)), h = Math.max(1, Math.ceil((b.y1 - b.y0) * k));
        const d = c.getContext("2d").getImageData(x0, y0, w, h).data;
        for (let i = 0; i < d.length; i += 4) {
          const [r, g, bl] = [d[i], d[i + 1], d[i + 2]];
          if (Math.max(r, g, bl) > 0xd8 + 6 || Math.max(r, g, bl) - Math.min(r, g, bl) > 14) return [r, g, bl];
        }
        return null;
      }, b);
      assert.notEqual(await probe({ x0: mx - 3, y0: my - 3, x1: mx + 3, y1: my + 3 }), null, "the probe misses the marker");
      for (const b of L.labels) {
        const bad = await probe(b);
        assert.equal(bad, null, `${zoom}, t = ${t}: pixel ${bad} in the label "${b.text}"`);
      }
    }
    await page.locator("#image").screenshot({ path: path.join(SHOTS, `image-${zoom}.png`) });
  }
  assert.deepEqual(errors, []);
  await page.close();
});

test("joints are named generically (q1, q2), not as the paper's arm (joint 2, joint 3)", async () => {
  for (const file of [PAGE, TWO_PAGE, VERDICT_PAGE]) {
    const { page, errors } = await open(file);
    const text = await page.evaluate(() => document.body.innerText);
    assert.ok(!/joint [23]\b|joints 2/i.test(text), `${path.basename(file)}: ${text.match(/.{0,40}joint.{0,40}/i)}`);
    const title = await page.textContent("#plot-voltage-readout >> xpath=.. >> h2");
    assert.ok(title.includes("q1") && title.includes("q2"), title);
    assert.ok((await page.textContent("#plot-voltage-readout")).includes("V(q1) = "));
    assert.ok((await page.textContent("#arm-readout")).includes("q1 = "));
    assert.deepEqual(errors, []);
    await page.close();
  }
});

test("each run's verdict is shown as summary.json has it: badge, every check, the sentences", async () => {
  const sums = [summaryOf(PAPER_DIR), summaryOf(TIGHT_DIR)];
  assert.equal(sums[0].verdict.pass, true);
  assert.equal(sums[1].verdict.pass, false);
  assert.ok(sums[1].verdict.failed.includes("reached"), JSON.stringify(sums[1].verdict.failed));
  const { page, errors } = await open(VERDICT_PAGE);
  for (const [k, s] of sums.entries()) {
    const v = s.verdict;
    const block = page.locator(`#verdict .verdict-run[data-run="${k}"]`);
    assert.equal(await block.getAttribute("data-pass"), String(v.pass));
    const badge = await block.locator(".badge").textContent();
    assert.equal(badge, v.pass ? "verdict: pass" : `verdict: FAIL (${v.failed.join(", ")})`);
    const rows = await block.locator("tbody tr").evaluateAll((trs) => trs.map((tr) => ({
      criterion: tr.dataset.criterion, holds: tr.classList.contains("holds"), cells: Array.from(tr.cells, (c) => c.textContent),
    })));
    assert.deepEqual(rows.map((r) => r.criterion), v.checks.map((c) => c.criterion));
    assert.deepEqual(rows.map((r) => r.holds), v.checks.map((c) => c.holds));
    rows.forEach((r, i) => {
      const m = Number(r.cells[2].split(" ")[0]), want = v.checks[i].measured;
      assert.ok(Math.abs(m - want) <= 1e-3 * Math.max(1, Math.abs(want)), `${r.criterion}: shown ${r.cells[2]}, summary.json ${want}`);
    });
    // settled, timing and finished are lower bounds; the rest upper bounds (sim's).
    const bound = Object.fromEntries(rows.map((r) => [r.criterion, r.cells[3].slice(0, 1)]));
    assert.equal(bound.reached, "≤");
    assert.equal(bound.finished, "≥");
    const warnings = await block.locator(".warnings li").allTextContents();
    assert.deepEqual(warnings, v.warnings);
    // The legend says it too.
    const legend = await page.locator("#legend label").nth(k).locator(".badge").textContent();
    assert.equal(legend, badge);
  }
  await page.locator("#verdict").screenshot({ path: path.join(SHOTS, "verdict.png") });
  assert.deepEqual(errors, []);
  await page.close();
});

// The bytes of a download started by clicking `selector`.
async function download(page, selector) {
  const [d] = await Promise.all([page.waitForEvent("download", { timeout: STEP }), page.click(selector)]);
  const file = await d.path();
  return { name: d.suggestedFilename(), bytes: fs.readFileSync(file) };
}

test("PNG and SVG export: the download happens, the PNG is a valid image of the view, the SVG a valid SVG", async () => {
  for (const file of [TWO_PAGE, HOSTILE_PAGE]) {
    const { page, errors, network } = await open(file);
    await page.evaluate(() => window.viewer.seek(5));
    const size = await page.evaluate(() => ({
      w: Math.ceil(Math.max(document.documentElement.scrollWidth, document.body.scrollWidth)),
      h: Math.ceil(Math.max(document.documentElement.scrollHeight, document.body.scrollHeight)),
    }));
    const png = await download(page, "#export-png");
    assert.equal(png.name, "amca-view-t5.000.png");
    const b = png.bytes;
    assert.deepEqual([...b.subarray(0, 8)], [0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a], "PNG signature");
    assert.equal(b.subarray(12, 16).toString("latin1"), "IHDR");
    assert.equal(b.readUInt32BE(16), size.w);
    assert.equal(b.readUInt32BE(20), size.h);
    assert.equal(b.subarray(b.length - 8, b.length - 4).toString("latin1"), "IEND");
    const svg = await download(page, "#export-svg");
    assert.equal(svg.name, "amca-view-t5.000.svg");
    const shot = path.join(SHOTS, `export-${path.basename(file, ".html")}`);
    fs.writeFileSync(`${shot}.png`, png.bytes);
    fs.writeFileSync(`${shot}.svg`, svg.bytes);
    assert.deepEqual(network, []);
    assert.deepEqual(errors, []);
    await page.close();

    // The browser decodes the PNG: its size, and drawn (not blank).
    const viewer = await context.newPage();
    await viewer.goto(pathToFileURL(`${shot}.png`).href);
    const img = await viewer.evaluate(async () => {
      const i = document.images[0];
      await i.decode();
      const c = document.createElement("canvas");
      c.width = i.naturalWidth; c.height = i.naturalHeight;
      const g = c.getContext("2d");
      g.drawImage(i, 0, 0);
      const d = g.getImageData(0, 0, c.width, c.height).data;
      let ink = 0;
      for (let k = 0; k < d.length; k += 4 * 13) if (d[k] < 200 || d[k + 1] < 200 || d[k + 2] < 200) ink++;
      return { w: i.naturalWidth, h: i.naturalHeight, ink: ink / (d.length / (4 * 13)) };
    });
    assert.deepEqual([img.w, img.h], [size.w, size.h]);
    assert.ok(img.ink > 0.05, `the PNG looks blank: ${img.ink}`);
    // The SVG parses as SVG (an XML error would show as <parsererror>), holds each canvas
    // as an embedded PNG and the run names as text, and runs no script.
    await viewer.goto(pathToFileURL(`${shot}.svg`).href);
    const doc = await viewer.evaluate(() => ({
      root: document.documentElement.localName,
      ns: document.documentElement.namespaceURI,
      errors: document.getElementsByTagName("parsererror").length,
      images: Array.from(document.getElementsByTagName("image"), (i) => i.getAttribute("href").slice(0, 22)),
      scripts: document.getElementsByTagName("script").length,
      text: Array.from(document.getElementsByTagName("text"), (t) => t.textContent).join("\n"),
      pwned: window.__pwned,
    }));
    assert.equal(doc.root, "svg");
    assert.equal(doc.ns, "http://www.w3.org/2000/svg");
    assert.equal(doc.errors, 0);
    assert.deepEqual(doc.images, Array(CANVASES.length).fill("data:image/png;base64,"));
    assert.equal(doc.scripts, 0);
    assert.equal(doc.pwned, undefined);
    assert.ok(doc.text.includes("t = 5.000 s"), "the time is in the SVG");
    if (file === HOSTILE_PAGE) {
      assert.ok(doc.text.includes("<!--<script>"), "the hostile name is text in the SVG");
      assert.ok(doc.text.includes("{{DATA}}<img src=x onerror=window.__pwned=1>"));
    } else {
      assert.ok(doc.text.includes("paper") && doc.text.includes("ideal"));
    }
    await viewer.screenshot({ path: `${shot}-svg.png` });
    await viewer.close();
  }
});

test("a link to a time: #t=5.2 opens there, a new hash seeks, 'link to this time' writes it", async () => {
  const { page, errors } = await open(PAGE, "#t=5.2");
  assert.equal(Number(await page.evaluate(() => document.body.dataset.t)), 5.2);
  assert.ok((await page.textContent("#time")).startsWith("t = 5.200 s"));
  assert.equal(Number(await page.$eval("#scrub", (s) => s.value)), 5.2);
  // The hash changes (a link followed, the address edited): the page seeks.
  await page.evaluate(() => { location.hash = "#t=2.5"; });
  await page.waitForFunction(() => Number(document.body.dataset.t) === 2.5, null, { timeout: STEP });
  // Among other fragment keys, and clamped to the run.
  await page.evaluate(() => { location.hash = "#x=1&t=1e9"; });
  await page.waitForFunction(() => Number(document.body.dataset.t) === window.viewer.duration, null, { timeout: STEP });
  // The button writes the cursor's time to the address.
  await page.evaluate(() => window.viewer.seek(3.3));
  await page.click("#link-time");
  assert.equal(await page.evaluate(() => location.hash), "#t=3.300");
  assert.equal(Number(await page.evaluate(() => document.body.dataset.t)), 3.3);
  assert.ok((await page.textContent("#status")).includes("#t=3.300"));
  // The address opens at that time again.
  await page.reload({ waitUntil: "load" });
  await page.waitForSelector("body[data-ready=true]", { timeout: STEP });
  assert.equal(Number(await page.evaluate(() => document.body.dataset.t)), 3.3);
  assert.deepEqual(errors, []);
  await page.close();
  // A fragment without a time, or with something else, opens at 0.
  for (const hash of ["#t=abc", "#top", "#tt=4"]) {
    const p = await open(PAGE, hash);
    assert.equal(Number(await p.page.evaluate(() => document.body.dataset.t)), 0, hash);
    assert.deepEqual(p.errors, []);
    await p.page.close();
  }
});

// The clinician's live traces on the session screen: each tendon's strain against its threshold, and the
// guidance torque at the shoulder, over the last minute of session time. Never shown to a patient (patient.js
// starts them for clinician and service accounts only).
//
// Data: the live telemetry's strain_tendons and threshold_tendons (%, in the order of the session view's
// tendons) and tau_shoulder ([AR, PE, SE] Nm; drawn as its magnitude). Decimated: one point per BIN_S of session
// time, holding the bin's highest strain and torque (a peak is never lost), at most WINDOW_S / BIN_S points per
// line; the charts are redrawn at most every REDRAW_MS, off the map's animation frames.
// Charts: uPlot, from the npm registry at setup (scripts/web_libs.sh, served under /web-libs/uplot/); without it
// the panel says so and the rest of the page works as before.

const WINDOW_S = 60;
const BIN_S = 0.25;
const REDRAW_MS = 250;
const HEIGHT = 120; // px per chart: both charts and the key beside the map on a laptop's screen
const LIB = "/web-libs/uplot";
// Okabe-Ito colours (distinct for the common colour-vision deficiencies), light enough on the dark panel
const COLOURS = ["#56b4e9", "#e69f00", "#2fd39b", "#cc79a7", "#f0e442", "#d55e00"];
const AXIS = { stroke: "#c5d0db", grid: { stroke: "rgba(255, 255, 255, 0.1)" }, ticks: { stroke: "rgba(255, 255, 255, 0.2)" } };

// for the browser tests and bench/web.py (window.cuffguardView.traces): the lines' labels, points per line, the
// highest guidance torque in the window (Nm), redraws and their times (ms), the uPlot instances
export const traceStats = { series: [], points: 0, torqueMax: 0, redraws: 0, redrawMs: [], error: null, charts: null };

const words = (name) => name.replace(/_/g, " ");
const peak = (a, b) => (a === null ? b : b === null ? a : Math.max(a, b));

/** Bins of the last WINDOW_S seconds: t (bin start, s of session time), strain per tendon, threshold per
 * tendon (null: the tendon does not count, or paused), torque magnitude (Nm). */
class Bins {
  constructor(n) {
    this.n = n;
    this.clear();
  }

  clear() {
    this.t = [];
    this.strain = Array.from({ length: this.n }, () => []);
    this.threshold = Array.from({ length: this.n }, () => []);
    this.torque = [];
  }

  add(m) {
    const start = Math.floor(m.t / BIN_S) * BIN_S;
    const last = this.t.length - 1;
    if (last >= 0 && start < this.t[last]) this.clear(); // session time went back: another run
    const strain = Array.isArray(m.strain_tendons) ? m.strain_tendons : [];
    const limits = Array.isArray(m.threshold_tendons) ? m.threshold_tendons : [];
    const torque = Array.isArray(m.tau_shoulder) ? Math.hypot(...m.tau_shoulder) : null;
    const value = (a, k) => (Number.isFinite(a[k]) ? a[k] : null);
    if (last < 0 || start > this.t[this.t.length - 1]) {
      this.t.push(start);
      for (let k = 0; k < this.n; k++) {
        this.strain[k].push(value(strain, k));
        this.threshold[k].push(value(limits, k));
      }
      this.torque.push(torque);
    } else {
      const i = this.t.length - 1;
      for (let k = 0; k < this.n; k++) {
        this.strain[k][i] = peak(this.strain[k][i], value(strain, k));
        if (value(limits, k) !== null) this.threshold[k][i] = value(limits, k);
      }
      this.torque[i] = peak(this.torque[i], torque);
    }
    while (this.t.length && this.t[0] < m.t - WINDOW_S) {
      this.t.shift();
      this.strain.forEach((a) => a.shift());
      this.threshold.forEach((a) => a.shift());
      this.torque.shift();
    }
  }
}

/** One threshold line for all tendons when they share it (the usual case), else one per tendon in its colour. */
function thresholdLines(bins) {
  const shared = bins.t.map((_, i) => {
    const values = bins.threshold.map((a) => a[i]).filter((v) => v !== null);
    return values.length === bins.n && values.every((v) => v === values[0]) ? values[0] : null;
  });
  const own = bins.threshold.map((a) => a.map((v, i) => (shared[i] === null ? v : null)));
  return [shared, ...own];
}

function chart(uPlot, box, label, series, yRange) {
  const opts = {
    width: Math.max(280, Math.floor(box.getBoundingClientRect().width)),
    height: HEIGHT,
    legend: { show: false },
    cursor: { show: false },
    select: { show: false },
    scales: { x: { time: false, range: [-WINDOW_S, 0] }, y: { range: yRange } },
    axes: [
      { ...AXIS, values: (u, ticks) => ticks.map((v) => (v === 0 ? "now" : `${v} s`)) },
      { ...AXIS, label, size: 56 },
    ],
    series: [{}, ...series],
  };
  return new uPlot(opts, [[], ...series.map(() => [])], box);
}

/** Start the traces in `panel` (the section#traces of patient.html) for the session view `view`; returns
 * push(message) for every telemetry message. */
export async function startTraces(panel, view) {
  const note = panel.querySelector("#traces-note");
  const tendons = view.tendons;
  const bins = new Bins(tendons.length);
  panel.hidden = false;
  let uPlot;
  try {
    uPlot = (await import(`${LIB}/uPlot.esm.js`)).default;
  } catch (e) {
    traceStats.error = `uPlot not loaded: ${e.message}`;
    note.textContent = "Live traces unavailable: the chart library (uPlot) is not installed on the server (scripts/setup.sh installs it).";
    return () => {};
  }
  const style = document.createElement("link");
  style.rel = "stylesheet";
  style.href = `${LIB}/uPlot.min.css`;
  document.head.append(style);
  const strainSeries = [
    ...tendons.map((t, k) => ({ label: `${words(t)}, %`, stroke: COLOURS[k % COLOURS.length], width: 2 })),
    { label: "threshold, %", stroke: "#ffffff", width: 2, dash: [8, 5] },
    ...tendons.map((t, k) => ({ label: `${words(t)} threshold, %`, stroke: COLOURS[k % COLOURS.length], width: 2, dash: [8, 5] })),
  ];
  const top = (u, min, max) => [0, Math.max(1, (max || 0) * 1.1)];
  const strainBox = panel.querySelector("#trace-strain");
  const torqueBox = panel.querySelector("#trace-torque");
  const strainChart = chart(uPlot, strainBox, "strain, %", strainSeries, top);
  const torqueChart = chart(uPlot, torqueBox, "torque, Nm", [{ label: "guidance torque, Nm", stroke: COLOURS[4], width: 2 }], top);
  traceStats.series = strainSeries.map((x) => x.label);
  traceStats.charts = { strain: strainChart, torque: torqueChart };
  renderKey(panel.querySelector("#traces-key"), tendons);
  window.addEventListener("resize", () => {
    for (const [c, box] of [[strainChart, strainBox], [torqueChart, torqueBox]]) {
      c.setSize({ width: Math.max(280, Math.floor(box.getBoundingClientRect().width)), height: HEIGHT });
    }
  });
  let latest = null;
  let dirty = false;
  setInterval(() => {
    if (!dirty || latest === null) return;
    dirty = false;
    const t0 = performance.now();
    const x = bins.t.map((t) => t + BIN_S - latest.t); // seconds before the newest message (0: now)
    // batch: drawn now (not in a later microtask), so the time below is the whole redraw's
    strainChart.batch(() => strainChart.setData([x, ...bins.strain, ...thresholdLines(bins)]));
    torqueChart.batch(() => torqueChart.setData([x, bins.torque]));
    updateKey(panel, bins, tendons);
    traceStats.points = bins.t.length;
    traceStats.torqueMax = bins.torque.reduce((a, b) => peak(a, b), null) || 0;
    traceStats.redraws += 1;
    traceStats.redrawMs.push(performance.now() - t0);
    if (traceStats.redrawMs.length > 240) traceStats.redrawMs.shift();
  }, REDRAW_MS);
  return (m) => {
    if (!Number.isFinite(m.t)) return;
    bins.add(m);
    latest = m;
    dirty = true;
  };
}

/** The key under the charts, with each line's latest value in words (the charts are pictures: this is the
 * same information as text). */
function renderKey(list, tendons) {
  const item = (colour, dashed, id, name, wide = false) => {
    const li = document.createElement("li");
    if (wide) li.className = "wide";
    const key = document.createElement("span");
    key.className = dashed ? "key dashed" : "key";
    key.style.borderColor = colour; // CSSOM, which the page's Content-Security-Policy allows
    const text = document.createElement("span");
    text.id = id;
    text.textContent = name;
    li.append(key, text);
    list.append(li);
  };
  tendons.forEach((t, k) => item(COLOURS[k % COLOURS.length], false, `trace-value-${k}`, words(t)));
  item("#ffffff", true, "trace-value-threshold", "threshold", true);
  item(COLOURS[4], false, "trace-value-torque", "guidance torque", true);
}

function updateKey(panel, bins, tendons) {
  const i = bins.t.length - 1;
  const fmt = (v, unit) => (v === null || v === undefined ? "–" : `${v.toFixed(2)} ${unit}`);
  const limits = bins.threshold.map((a) => a[i]);
  const shared = limits.every((v) => v !== null && v === limits[0]);
  tendons.forEach((t, k) => {
    const own = shared ? "" : limits[k] === null ? " (not limited)" : ` of ${limits[k]} %`;
    setText(panel.querySelector(`#trace-value-${k}`), `${words(t)} ${fmt(bins.strain[k][i], "%")}${own}`);
  });
  setText(panel.querySelector("#trace-value-threshold"), shared ? `threshold ${limits[0]} % (all tendons)` : "threshold: each tendon's own (dashed)");
  setText(panel.querySelector("#trace-value-torque"), `guidance torque ${fmt(bins.torque[i], "Nm")}`);
}

function setText(el, text) {
  if (el && el.textContent !== text) el.textContent = text;
}

// Time series with uPlot: the stack weights, ||f_e|| with the fi and fs thresholds (when a
// SET_PARAMS on the bus named them), the EE and null-space errors. x: robot time, s.

import uPlot from 'uplot';
import 'uplot/dist/uPlot.min.css';

const kWindow = 20;   // s of robot time shown
const kColors = ['#2ecc71', '#3498db', '#e67e22', '#9b59b6', '#e74c3c', '#1abc9c'];

class Series {
  constructor(el, labels, extra = {}) {
    this.el = el;
    this.labels = labels;
    this.data = [[], ...labels.map(() => [])];
    const series = [{}, ...labels.map((l, i) => ({ label: l, stroke: kColors[i % kColors.length], width: 1.5 }))];
    this.plot = new uPlot({
      width: Math.max(el.clientWidth, 200), height: 130, series,
      scales: { x: { time: false }, ...(extra.scales || {}) },
      axes: [{ stroke: '#8899aa', grid: { stroke: '#2a3440' } }, { stroke: '#8899aa', grid: { stroke: '#2a3440' } }],
      legend: { live: false },
    }, this.data, el);
    new ResizeObserver(() => this.plot.setSize({ width: Math.max(el.clientWidth, 200), height: 130 })).observe(el);
  }

  push(t, values) {
    const x = this.data[0];
    if (x.length && t < x[x.length - 1]) this.clear();  // a new session or a replay restarted
    x.push(t);
    values.forEach((v, i) => this.data[i + 1].push(v));
    while (x.length && x[0] < t - kWindow) this.data.forEach((d) => d.shift());
  }

  clear() { this.data.forEach((d) => { d.length = 0; }); }
  redraw() { this.plot.setData(this.data); }
  destroy() { this.plot.destroy(); }
}

export class Plots {
  constructor() {
    this.weights = null;
    this.weightNames = '';
    this.force = new Series(document.getElementById('plot-force'), ['||f_e||', 'fi', 'fs']);
    this.errors = new Series(document.getElementById('plot-errors'), ['EE', 'null space']);
    this.fi = null;
    this.fs = null;
    this.lastDraw = 0;
  }

  setParams(names, values) {
    names.forEach((n, i) => {
      if (n === 'fi') this.fi = values[i];
      if (n === 'fs') this.fs = values[i];
    });
  }

  onState(s) {
    const c = s.controller;
    if (!c || s.utime < 0) return;
    const t = s.utime * 1e-6;
    const names = JSON.stringify(c.stack_names);
    if (names !== this.weightNames) {
      if (this.weights) this.weights.destroy();
      const el = document.getElementById('plot-weights');
      el.textContent = '';
      this.weights = new Series(el, c.stack_names, { scales: { y: { range: [0, 1] } } });
      this.weightNames = names;
    }
    this.weights.push(t, c.weights);
    this.force.push(t, [c.force_norm, this.fi, this.fs]);
    this.errors.push(t, [c.ee_position_error, c.ns_link ? c.ns_error : null]);
    const now = performance.now();
    if (now - this.lastDraw > 66) {  // about 15 redraws per second are enough for a person
      this.lastDraw = now;
      this.weights.redraw();
      this.force.redraw();
      this.errors.redraw();
    }
  }
}
